//! guider's fuzz targets (issue 17, point 4). Each binary of `src/bin/` runs one function of
//! [`targets`] (or [`config_target`]) under AFL++; see docs/reliability.md, "Fuzzing".

pub mod targets;

#[cfg(feature = "config")]
pub mod config_target;
