//! Measures of a simulated operator's driving, taken from a trial's odometry and events alone
//! (not from the style's parameters), to check that the styles differ where they claim to:
//! mean speed, share of time paused, heading noise and reaction delay.
//!
//! Over the navigation phase (first motion to `nav_contact`), with speed ‖(v_x, v_y)‖:
//! - **mean speed**: the mean speed over the samples moving faster than 0.05 m/s;
//! - **pause share**: the fraction of samples slower than 0.05 m/s, leaving out the reaction
//!   waits (a cue given at rest until the next motion);
//! - **heading noise**: the RMS of ω minus its centred 2-s moving average, over the samples faster
//!   than 0.1 m/s (the high-pass part of the yaw rate: steering jitter rather than turns);
//! - **reaction delay**: for each navigation cue given while the base was at rest, the time to
//!   the first sample with speed > 0.02 m/s or |ω| > 0.05 rad/s.

use crate::trial::Trial;

/// Speed below which a sample counts as paused (m/s).
pub const PAUSE_SPEED: f64 = 0.05;
/// Speed above which a sample enters the heading-noise measure (m/s).
pub const CRUISE_SPEED: f64 = 0.1;
/// Half width of the moving average of the heading-noise measure (s).
pub const HIGH_PASS_HALF_WIDTH: f64 = 1.0;

/// Sums over one or more trials.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DrivingMeasures {
    moving: (f64, usize),
    paused: (usize, usize),
    residual: (f64, usize),
    /// Reaction delays (s), one per navigation cue given at rest.
    pub reaction_delays: Vec<f64>,
}

impl DrivingMeasures {
    /// The measures of one trial.
    pub fn of(t: &Trial) -> Self {
        let mut m = Self::default();
        m.add(t);
        m
    }

    /// Adds a trial's samples.
    pub fn add(&mut self, t: &Trial) {
        let Some(contact) = t.event("nav_contact").map(|e| e.t_ns) else {
            return;
        };
        let od = &t.odom;
        let moving = |i: usize| od[i].speed() > 0.02 || od[i].wz.abs() > 0.05;
        let Some(first) = (0..od.len()).find(|&i| moving(i)) else {
            return;
        };
        // Reaction waits: from a cue given at rest to the next motion.
        let mut waits: Vec<(i64, i64)> = Vec::new();
        for e in t.events_named("cue").filter(|e| e.t_ns <= contact) {
            let Some(i) = od.iter().position(|o| o.t_ns >= e.t_ns) else {
                continue;
            };
            if od[i].speed() >= 0.01 || od[i].wz.abs() >= 0.01 {
                continue;
            }
            if let Some(j) = (i..od.len()).find(|&j| moving(j)) {
                waits.push((od[i].t_ns, od[j].t_ns));
                self.reaction_delays
                    .push((od[j].t_ns - e.t_ns) as f64 * 1e-9);
            }
        }
        let half = (HIGH_PASS_HALF_WIDTH / (t.odom_period_ns as f64 * 1e-9)).round() as usize;
        for i in first..od.len() {
            let o = &od[i];
            if o.t_ns > contact {
                break;
            }
            let v = o.speed();
            if v >= PAUSE_SPEED {
                self.moving.0 += v;
                self.moving.1 += 1;
            }
            if !waits.iter().any(|&(a, b)| o.t_ns >= a && o.t_ns < b) {
                self.paused.1 += 1;
                if v < PAUSE_SPEED {
                    self.paused.0 += 1;
                }
            }
            if v > CRUISE_SPEED {
                let (a, b) = (i.saturating_sub(half), (i + half).min(od.len() - 1));
                let mean = od[a..=b].iter().map(|s| s.wz).sum::<f64>() / (b - a + 1) as f64;
                self.residual.0 += (o.wz - mean).powi(2);
                self.residual.1 += 1;
            }
        }
    }

    /// Mean speed while moving (m/s).
    pub fn mean_speed(&self) -> f64 {
        self.moving.0 / self.moving.1.max(1) as f64
    }

    /// Share of navigation time paused (1).
    pub fn pause_share(&self) -> f64 {
        self.paused.0 as f64 / self.paused.1.max(1) as f64
    }

    /// RMS high-pass yaw rate while cruising (rad/s).
    pub fn heading_noise(&self) -> f64 {
        (self.residual.0 / self.residual.1.max(1) as f64).sqrt()
    }

    /// Mean reaction delay (s), `None` without cues at rest.
    pub fn mean_reaction_delay(&self) -> Option<f64> {
        (!self.reaction_delays.is_empty())
            .then(|| self.reaction_delays.iter().sum::<f64>() / self.reaction_delays.len() as f64)
    }
}
