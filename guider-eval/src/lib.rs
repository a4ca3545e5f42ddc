//! # guider-eval
//!
//! GUIDER's evaluation as a library, for the `guider` binary and for any other program or
//! notebook: a recording replayed through a pipeline ([`replay`]), the paper's metrics on its
//! timelines ([`metrics`]), its intent readout as ROS 2 messages for Foxglove ([`intent_mcap`]), the paired statistics ([`stats`]), the benchmark table over a folder
//! of trials ([`evaluate`]) and the ablation of config variants ([`ablate`]). With the `plot`
//! feature (on by default) the replay also draws its PNG figures ([`plot`]). [`perceive`] runs
//! one RGB-D snapshot through a config's perception stages and writes their outputs; with the
//! `perception-bench` feature (on by default) [`perception_bench`] scores that perception on
//! rendered scenes against their exact truth.
//!
//! The evaluation reads recordings through `guider-bag` and runs whichever plugins the program
//! links: it names no cue or belief layer itself. Where it loads a config it goes through a
//! [`ConfigSource`] (the registry and the built-in default config of the calling program).
//! Every error is an [`EvalError`]; its message is the one-line text the binary prints.

pub mod ablate;
pub mod error;
pub mod evaluate;
pub mod intent_mcap;
pub mod metrics;
#[cfg(feature = "plot")]
pub mod perceive;
#[cfg(feature = "perception-bench")]
pub mod perception_bench;
#[cfg(feature = "plot")]
pub mod plot;
pub mod progress;
pub mod replay;
pub mod shard;
pub mod source;
pub mod stats;

pub use error::EvalError;
pub use source::ConfigSource;
