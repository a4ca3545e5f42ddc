//! The human-like path follower: pure pursuit (Coulter 1992) towards a lookahead point on the
//! planned path, with the speed a driver chooses: cruise speed, slower in turns (a lateral
//! acceleration limit on the pursuit curvature and a cos α factor for the heading error), and a
//! braking profile planned to stop at the goal plus the participant's overshoot.
//!
//! With the lookahead point at arc length s + L_d and α its bearing relative to the heading:
//! κ = 2 sin α / L_d, v = min(v_c (1 + n_v) max(0.25, cos α), √(a_lat / |κ|), √(2 a_dec (d + o))),
//! ω = v κ + n_ω, where d is the remaining distance to the goal, o the overshoot, n_v and n_ω the
//! operator's speed and heading-rate noise.

use crate::path::Polyline;
use crate::pose2::{wrap_angle, Pose2};

/// Lateral acceleration a driver accepts in a turn (m/s²).
pub const LATERAL_ACCEL: f64 = 0.35;

/// Where the robot is relative to its path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pursuit {
    /// Arc length of the nearest path point (m).
    pub s: f64,
    /// Bearing α of the lookahead point relative to the heading (rad).
    pub alpha: f64,
    /// Pursuit curvature κ = 2 sin α / L_d (1/m).
    pub curvature: f64,
    /// Signed distance left to the goal (m): arc length on the path, along the final heading
    /// over the last 0.5 m (negative once past the goal).
    pub remaining: f64,
}

/// Pursuit geometry of `pose` on `path`, searching the nearest point within
/// [s_prev − 0.5, s_prev + 1.5] m.
pub fn pursue(path: &Polyline, s_prev: f64, pose: &Pose2, lookahead: f64) -> Pursuit {
    let p = [pose.x, pose.y];
    let len = path.length();
    let s = path.project(p, s_prev - 0.5, s_prev + 1.5);
    let la = path.point_at(s + lookahead);
    let alpha = wrap_angle((la[1] - p[1]).atan2(la[0] - p[0]) - pose.yaw);
    let remaining = if s >= len - 0.5 {
        let end = path.end();
        let h = path.heading_at(len);
        (end[0] - p[0]) * h.cos() + (end[1] - p[1]) * h.sin()
    } else {
        len - s
    };
    Pursuit {
        s,
        alpha,
        curvature: 2.0 * alpha.sin() / lookahead,
        remaining,
    }
}

/// The forward speed the driver aims for (m/s), given the cruise speed already perturbed by the
/// speed noise, the pursuit, the braking deceleration and the overshoot (m).
pub fn target_speed(cruise: f64, p: &Pursuit, decel: f64, overshoot: f64) -> f64 {
    let turn = cruise * p.alpha.cos().max(0.25);
    let lateral = if p.curvature.abs() > 1e-9 {
        (LATERAL_ACCEL / p.curvature.abs()).sqrt()
    } else {
        f64::INFINITY
    };
    let stop = (2.0 * decel * (p.remaining + overshoot).max(0.0)).sqrt();
    turn.min(lateral).min(stop).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pursuit_of_a_straight_path() {
        let path = Polyline::new(vec![[0.0, 0.0], [10.0, 0.0]]);
        // 0.2 m left of the path, heading along it, lookahead 1 m: α = −atan(0.2 / 1).
        let p = pursue(&path, 2.8, &Pose2::new(3.0, 0.2, 0.0), 1.0);
        assert!((p.s - 3.0).abs() < 1e-12);
        assert!((p.alpha + (0.2f64).atan()).abs() < 1e-12);
        assert!((p.remaining - 7.0).abs() < 1e-12);
        // Past the goal the remaining distance turns negative.
        let q = pursue(&path, 9.8, &Pose2::new(10.1, 0.0, 0.0), 1.0);
        assert!((q.remaining + 0.1).abs() < 1e-12, "{q:?}");
        // Braking: √(2 · 0.5 · (0.09 + 0.01)) = √0.1.
        let near = Pursuit {
            remaining: 0.09,
            alpha: 0.0,
            curvature: 0.0,
            s: 0.0,
        };
        assert!((target_speed(0.5, &near, 0.5, 0.01) - 0.1f64.sqrt()).abs() < 1e-12);
        // In a turn of κ = 1.4 1/m the lateral limit √(0.35 / 1.4) = 0.5 binds below 0.6.
        let turn = Pursuit {
            remaining: 5.0,
            alpha: 0.0,
            curvature: 1.4,
            s: 0.0,
        };
        assert!((target_speed(0.6, &turn, 0.5, 0.0) - 0.5).abs() < 1e-12);
    }
}
