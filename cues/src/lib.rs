//! # guider-cues
//!
//! Cue plugins: each turns observations (odometry, the TCP stream, images) into evidence for a
//! belief layer. One plugin per file, named after what it computes; each registers itself with
//! `inventory::submit!` at the bottom of its file.

pub mod motion_evidence;
pub mod tcp_kinematics;

/// Referenced by the binary and the tests so the linker keeps this crate's registrations.
pub fn link() {}
