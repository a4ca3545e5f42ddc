//! The omnidirectional base's motion: body-frame velocity commands limited in acceleration,
//! integrated into the map pose, and a safety field that stops any translation which would bring
//! the disk footprint nearer than its radius to an obstacle (as the KMR's laser safety fields do),
//! so the simulated robot never touches an occupied cell whatever the operator commands.
//!
//! Over one control period Δt the body velocities ramp linearly from their current values to the
//! rate-limited command (|Δ(v_x, v_y)| ≤ a Δt with a the acceleration when speeding up and the
//! deceleration when slowing down; |Δω| ≤ α Δt); the pose is integrated with `substeps`
//! midpoint steps: ψ_mid = ψ + ω h / 2, (x, y) += R(ψ_mid) (v_x, v_y) h, ψ += ω h.

use crate::clearance::ClearanceMap;
use crate::pose2::Pose2;

/// Pose and body-frame velocities of the base.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseState {
    /// Pose in the map frame.
    pub pose: Pose2,
    /// Forward velocity v_x (m/s, base_link).
    pub vx: f64,
    /// Lateral velocity v_y (m/s, base_link, +y to the left).
    pub vy: f64,
    /// Yaw rate ω (rad/s).
    pub wz: f64,
}

impl BaseState {
    /// At rest at `pose`.
    pub fn at_rest(pose: Pose2) -> Self {
        Self {
            pose,
            vx: 0.0,
            vy: 0.0,
            wz: 0.0,
        }
    }

    /// Planar speed √(v_x² + v_y²) (m/s).
    pub fn speed(&self) -> f64 {
        self.vx.hypot(self.vy)
    }
}

/// A body-frame velocity command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BaseCommand {
    /// Forward velocity (m/s).
    pub vx: f64,
    /// Lateral velocity (m/s).
    pub vy: f64,
    /// Yaw rate (rad/s).
    pub wz: f64,
}

/// Acceleration limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseLimits {
    /// Largest acceleration when speeding up (m/s²).
    pub accel: f64,
    /// Largest deceleration when slowing down (m/s²).
    pub decel: f64,
    /// Largest yaw acceleration (rad/s²).
    pub angular_accel: f64,
}

/// Advances the base by one control period `dt` (s) towards `cmd`. Returns the new state and
/// whether the safety field stopped a translation (then the position is unchanged and the
/// linear velocities are zero).
pub fn step(
    s: &BaseState,
    cmd: BaseCommand,
    limits: &BaseLimits,
    dt: f64,
    substeps: u32,
    clearance: &ClearanceMap,
    radius: f64,
) -> (BaseState, bool) {
    let (dvx, dvy) = (cmd.vx - s.vx, cmd.vy - s.vy);
    let dn = dvx.hypot(dvy);
    let speeding_up = cmd.vx.hypot(cmd.vy) > s.speed();
    let amax = if speeding_up {
        limits.accel
    } else {
        limits.decel
    } * dt;
    let k = if dn > amax { amax / dn } else { 1.0 };
    let (vx1, vy1) = (s.vx + k * dvx, s.vy + k * dvy);
    let dw = (cmd.wz - s.wz).clamp(-limits.angular_accel * dt, limits.angular_accel * dt);
    let wz1 = s.wz + dw;
    let n = substeps.max(1);
    let h = dt / n as f64;
    let (mut x, mut y, mut yaw) = (s.pose.x, s.pose.y, s.pose.yaw);
    for j in 0..n {
        let t = (j as f64 + 0.5) / n as f64;
        let (vx, vy, wz) = (
            s.vx + t * (vx1 - s.vx),
            s.vy + t * (vy1 - s.vy),
            s.wz + t * (wz1 - s.wz),
        );
        let mid = yaw + wz * h / 2.0;
        let (sn, cs) = mid.sin_cos();
        x += (cs * vx - sn * vy) * h;
        y += (sn * vx + cs * vy) * h;
        yaw += wz * h;
    }
    let yaw = crate::pose2::wrap_angle(yaw);
    let moved = (x - s.pose.x).abs() > 0.0 || (y - s.pose.y).abs() > 0.0;
    if moved && clearance.exact(x, y, radius) < radius {
        let stopped = BaseState {
            pose: Pose2::new(s.pose.x, s.pose.y, yaw),
            vx: 0.0,
            vy: 0.0,
            wz: wz1,
        };
        return (stopped, true);
    }
    (
        BaseState {
            pose: Pose2::new(x, y, yaw),
            vx: vx1,
            vy: vy1,
            wz: wz1,
        },
        false,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use guider_core::grid::{GridGeometry, OccupancyGrid};

    fn open(wall_x: Option<f64>) -> ClearanceMap {
        let g = GridGeometry {
            width: 200,
            height: 100,
            resolution: 0.05,
            origin: [-5.0, -2.5],
        };
        let mut occ = vec![0i8; g.len()];
        if let Some(wx) = wall_x {
            for (i, o) in occ.iter_mut().enumerate() {
                if g.centre(i)[0] >= wx {
                    *o = 1;
                }
            }
        }
        ClearanceMap::new(&OccupancyGrid { geometry: g, occ })
    }

    const LIM: BaseLimits = BaseLimits {
        accel: 0.5,
        decel: 1.0,
        angular_accel: 2.0,
    };

    #[test]
    fn accelerations_are_limited_and_arcs_integrate() {
        let m = open(None);
        let mut s = BaseState::at_rest(Pose2::new(0.0, 0.0, 0.0));
        let cmd = BaseCommand {
            vx: 0.4,
            vy: 0.0,
            wz: 0.0,
        };
        (s, _) = step(&s, cmd, &LIM, 0.05, 4, &m, 0.4);
        // 0.5 m/s² for 0.05 s: 0.025 m/s, and the position covers the ramp's mean speed.
        assert!((s.vx - 0.025).abs() < 1e-12);
        assert!((s.pose.x - 0.025 / 2.0 * 0.05).abs() < 1e-12);
        for _ in 0..100 {
            (s, _) = step(&s, cmd, &LIM, 0.05, 4, &m, 0.4);
        }
        assert!((s.vx - 0.4).abs() < 1e-12);
        // A full circle at v = 0.2 m/s, ω = 0.4 rad/s (radius 0.5 m) returns to its start.
        let mut c = BaseState {
            pose: Pose2::new(0.0, 0.0, 0.0),
            vx: 0.2,
            vy: 0.0,
            wz: 0.4,
        };
        let turn = BaseCommand {
            vx: 0.2,
            vy: 0.0,
            wz: 0.4,
        };
        let steps = (std::f64::consts::TAU / 0.4 / 0.05).round() as usize;
        for _ in 0..steps {
            (c, _) = step(&c, turn, &LIM, 0.05, 4, &m, 0.4);
        }
        // 15.71 s of circle in 314 steps of 0.05 s: 15.70 s, 0.004 rad short of the start.
        assert!(c.pose.x.hypot(c.pose.y) < 0.01, "{:?}", c.pose);
    }

    #[test]
    fn the_safety_field_stops_before_a_wall() {
        let m = open(Some(2.0));
        let mut s = BaseState::at_rest(Pose2::new(0.0, 0.0, 0.0));
        let cmd = BaseCommand {
            vx: 0.5,
            vy: 0.0,
            wz: 0.0,
        };
        let mut blocked = false;
        for _ in 0..400 {
            let b;
            (s, b) = step(&s, cmd, &LIM, 0.05, 4, &m, 0.4);
            blocked |= b;
        }
        assert!(blocked);
        // The wall's first cells start at x = 2.0: the footprint stops within one step
        // (0.025 m at 0.5 m/s) of touching them.
        assert!(s.pose.x <= 1.6 + 1e-9 && s.pose.x > 1.57, "{}", s.pose.x);
        assert_eq!(s.vx, 0.0);
    }
}
