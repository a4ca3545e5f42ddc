//! Planar poses (x, y, yaw) of the mobile base in the map frame, and their 3-D form
//! (base_link at floor height), as the odometry and the map → base_link transform carry them.

use guider_core::vision::Pose;
use nalgebra::{Translation3, UnitQuaternion};
use serde::Deserialize;

/// A planar pose in the map frame.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose2 {
    /// x (m, map frame). Required; finite.
    pub x: f64,
    /// y (m, map frame). Required; finite.
    pub y: f64,
    /// Heading from map +x (rad, counter-clockwise). Required; finite.
    pub yaw: f64,
}

impl Pose2 {
    /// A pose.
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }

    /// The 3-D pose of base_link in the map (z = 0, rotation about z by `yaw`):
    /// `p_map = pose · p_base`.
    pub fn to_pose(&self) -> Pose {
        Pose::from_parts(
            Translation3::new(self.x, self.y, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, self.yaw),
        )
    }

    /// A base-frame point `[x, y]` in the map frame.
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        [self.x + c * p[0] - s * p[1], self.y + s * p[0] + c * p[1]]
    }

    /// A map-frame point `[x, y]` in the base frame.
    pub fn inverse_apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (p[0] - self.x, p[1] - self.y);
        [c * dx + s * dy, -s * dx + c * dy]
    }
}

/// The angle wrapped into (−π, π].
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let r = a - tau * (a / tau).round();
    if r <= -std::f64::consts::PI {
        r + tau
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planar_and_3d_forms_agree() {
        let p = Pose2::new(2.0, -1.0, 0.7);
        let q = p.apply([0.5, 0.25]);
        let r = p.to_pose() * nalgebra::Point3::new(0.5, 0.25, 0.3);
        assert!((q[0] - r.x).abs() < 1e-12 && (q[1] - r.y).abs() < 1e-12);
        assert!((r.z - 0.3).abs() < 1e-12);
        let back = p.inverse_apply(q);
        assert!((back[0] - 0.5).abs() < 1e-12 && (back[1] - 0.25).abs() < 1e-12);
        assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5 - std::f64::consts::TAU) + 0.5).abs() < 1e-12);
    }
}
