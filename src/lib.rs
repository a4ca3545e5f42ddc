//! # guider
//!
//! The GUIDER command-line program's library half: input readers, output writers, plots, the
//! built-in demo scene and the stage commands. The framework is `guider-core`; the plugins are
//! `guider-cues`, `guider-fusion` and `guider-forecaster`.

pub mod cli;
pub mod commands;
pub mod demo;
pub mod record;
pub mod scan;
pub mod simulate;
pub mod slurm;
pub mod train_forecaster;

/// Keeps every plugin crate linked (their `inventory` registrations would otherwise be dropped).
pub fn link_plugins() {
    guider_cues::link();
    guider_fusion::link();
    guider_baselines::link();
    guider_forecaster::link();
}
