//! Simulation settings that are not part of the world, the task or the operator: sample rates,
//! integration sub-steps, image resolution, the time limit (the paper's trials had at most 15
//! minutes, §"Experimental Tasks") and the tail recorded after the grasp command.

use guider_core::Range;
use serde::Deserialize;

use crate::error::{check, parse_toml, SimError};

const FILE: &str = "simulation";

/// Simulation settings (a TOML table; every key optional).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Base odometry rate (Hz); the operator's controls update at this rate too; the period is
    /// rounded to whole nanoseconds. Default 20; range [1, 1000].
    pub odom_rate: f64,
    /// TCP sample rate (Hz), period rounded to whole nanoseconds. Default 250; range [1, 2000].
    pub tcp_rate: f64,
    /// Integration sub-steps of the base per odometry period. Default 4; range [1, 100].
    pub base_substeps: u32,
    /// Divides the camera image size and intrinsics (1 = 640 × 480; 8 = 80 × 60, for fast
    /// tests). Default 1; range [1, 16].
    pub image_downscale: u32,
    /// Longest trial (s): an operator still driving then is an error. Default 900 (15 min);
    /// range (0, 36000].
    pub max_duration: f64,
    /// Recorded time after the grasp command (s). Default 1.0; range [0, 60].
    pub tail: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            odom_rate: 20.0,
            tcp_rate: 250.0,
            base_substeps: 4,
            image_downscale: 1,
            max_duration: 900.0,
            tail: 1.0,
        }
    }
}

impl SimConfig {
    /// Parses and validates a settings table.
    pub fn from_toml_str(text: &str) -> Result<SimConfig, SimError> {
        let c: SimConfig = parse_toml(FILE, text)?;
        c.validate()?;
        Ok(c)
    }

    /// Checks every key.
    pub fn validate(&self) -> Result<(), SimError> {
        check(
            FILE,
            "odom_rate",
            self.odom_rate,
            Range::new(1.0, true, 1000.0, true),
        )?;
        check(
            FILE,
            "tcp_rate",
            self.tcp_rate,
            Range::new(1.0, true, 2000.0, true),
        )?;
        check(
            FILE,
            "base_substeps",
            self.base_substeps as f64,
            Range::new(1.0, true, 100.0, true),
        )?;
        check(
            FILE,
            "image_downscale",
            self.image_downscale as f64,
            Range::new(1.0, true, 16.0, true),
        )?;
        check(
            FILE,
            "max_duration",
            self.max_duration,
            Range::new(0.0, false, 36_000.0, true),
        )?;
        check(FILE, "tail", self.tail, Range::new(0.0, true, 60.0, true))
    }

    /// Odometry period (ns).
    pub fn odom_period_ns(&self) -> i64 {
        (1e9 / self.odom_rate).round() as i64
    }

    /// TCP period (ns).
    pub fn tcp_period_ns(&self) -> i64 {
        (1e9 / self.tcp_rate).round() as i64
    }
}

/// Seconds to whole nanoseconds (rounded; saturating).
pub fn ns(seconds: f64) -> i64 {
    let v = (seconds * 1e9).round();
    if v >= i64::MAX as f64 {
        i64::MAX
    } else if v <= i64::MIN as f64 {
        i64::MIN
    } else {
        v as i64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn periods_and_validation() {
        let c = SimConfig::default();
        assert_eq!(c.odom_period_ns(), 50_000_000);
        assert_eq!(c.tcp_period_ns(), 4_000_000);
        let e = SimConfig::from_toml_str("odom_rate = 0.5").unwrap_err();
        assert_eq!(e.key(), Some("odom_rate"));
        let e = SimConfig::from_toml_str("odom_rates = 5").unwrap_err();
        assert!(e.to_string().contains("odom_rates"), "{e}");
        assert_eq!(SimConfig::from_toml_str("tail = 2.0").unwrap().tail, 2.0);
        assert_eq!(ns(1.5), 1_500_000_000);
    }
}
