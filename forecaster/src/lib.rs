//! # guider-forecaster
//!
//! The learned manipulation baseline, in the spirit of Robot Trajectron (Song et al., 2024): a
//! mixture density network over the last second of TCP motion ([`features`], [`model`]), its
//! training by negative log-likelihood ([`train`], run by `guider train-forecaster`) and the
//! `manip.learned_forecast` plugin ([`learned_forecast`]). A crate of its own because it brings
//! an ML framework (candle): `guider-cues`, `guider-fusion` and gripper-plugin crates must not
//! pull it (`docs/architecture.md`).

pub mod features;
pub mod learned_forecast;
pub mod model;
pub mod train;

/// Referenced by the binary and the tests so the linker keeps this crate's registration.
pub fn link() {}
