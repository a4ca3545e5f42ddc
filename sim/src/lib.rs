//! # guider-sim
//!
//! The synthetic GUIDER benchmark (paper §"Experimental Evaluation"): a warehouse world with four
//! regions of interest, simulated operators who drive and reach like people, the five trials
//! T1-T5, the six-view scan with the snapshot perception uses, and the ground truth the paper's
//! annotators made. [`simulate()`] produces one [`Trial`] in memory; the recorder writes it as a
//! rosbag2 MCAP file.
//!
//! ```no_run
//! use guider_sim::{defaults, simulate, Style};
//! let world = defaults::warehouse()?;
//! let task = defaults::task("T2")?;
//! let style = Style::participant(1, 7)?;
//! let trial = simulate(&world, &task, &style, 1, 7)?;
//! assert_eq!(trial.truth.len(), 2); // R4, then R3 and the yellow cube at the cue
//! # Ok::<(), guider_sim::SimError>(())
//! ```
//!
//! Models (one per module, each documented with its equations; `docs/simulation.md` collects
//! them with every parameter):
//! - world: [`world`] (TOML world file), [`rect`], [`rasterise`] (occupancy grid), [`clearance`]
//!   (distance transform);
//! - operators: [`operator`] (styles, population), [`planner`] (A* with style cost), [`path`],
//!   [`follower`] (pure pursuit), [`ou_process`] (correlated noise), [`base_dynamics`],
//!   [`navigation`] (the driving state machine), [`min_jerk`], [`tremor`], [`arm`] (reaches);
//! - tasks: [`task`];
//! - sensing: [`scan`], [`artefacts`];
//! - ground truth: [`truth`], [`shape_extent`];
//! - the trial: [`trial`], [`simulate`](mod@simulate), [`config`], [`seed`], [`fingerprint`](mod@fingerprint),
//!   [`metrics`], [`defaults`].

pub mod arm;
pub mod artefacts;
pub mod base_dynamics;
pub mod clearance;
pub mod config;
pub mod defaults;
pub mod error;
pub mod fingerprint;
pub mod follower;
pub mod metrics;
pub mod min_jerk;
pub mod navigation;
pub mod operator;
pub mod ou_process;
pub mod path;
pub mod planner;
pub mod pose2;
pub mod rasterise;
pub mod rect;
pub mod scan;
pub mod seed;
pub mod shape_extent;
pub mod simulate;
pub mod task;
pub mod tremor;
pub mod trial;
pub mod truth;
pub mod world;

pub use config::SimConfig;
pub use error::SimError;
pub use fingerprint::fingerprint;
pub use metrics::DrivingMeasures;
pub use operator::{ArmStyle, NavStyle, Population, Style};
pub use pose2::Pose2;
pub use simulate::{simulate, simulate_with};
pub use task::{Task, TaskSpec};
pub use trial::{Event, OdomState, RegionTruth, TcpState, Trial, TruthChange, TruthObject, View};
pub use world::{ArmMode, World, WorldSpec};
