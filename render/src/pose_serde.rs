//! Serde form of a rigid pose in a world file (paper §"Scene Acquisition": the transforms
//! T_i ∈ SE(3) that place frames in the base frame).
//!
//! A pose is written as a table `{ translation = [x, y, z], rotation = [qx, qy, qz, qw] }` (metres,
//! quaternion in ROS order, the same convention as guider's pose files) or, more conveniently by
//! hand, `{ translation = [x, y, z], rpy = [roll, pitch, yaw] }` (radians, ROS fixed-axis order:
//! R = R_z(yaw) R_y(pitch) R_x(roll)). Both keys are optional (zero translation, identity rotation);
//! giving both `rotation` and `rpy` is an error. A pose is always written back with `rotation`.

use guider_core::vision::{pose_from_ros, Pose};
use nalgebra::{Translation3, UnitQuaternion};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseIn {
    #[serde(default)]
    translation: [f64; 3],
    #[serde(default)]
    rotation: Option<[f64; 4]>,
    #[serde(default)]
    rpy: Option<[f64; 3]>,
}

#[derive(Serialize)]
struct PoseOut {
    translation: [f64; 3],
    rotation: [f64; 4],
}

/// Converts the table form to a pose, with a message naming what is wrong.
fn from_repr(p: PoseIn) -> Result<Pose, String> {
    match (p.rotation, p.rpy) {
        (Some(_), Some(_)) => Err("give either `rotation` or `rpy`, not both".into()),
        (Some(q), None) => pose_from_ros(p.translation, q),
        (None, rpy) => {
            let [roll, pitch, yaw] = rpy.unwrap_or([0.0; 3]);
            if !p
                .translation
                .iter()
                .chain([roll, pitch, yaw].iter())
                .all(|v| v.is_finite())
            {
                return Err("translation and rpy must be finite".into());
            }
            let [x, y, z] = p.translation;
            Ok(Pose::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_euler_angles(roll, pitch, yaw),
            ))
        }
    }
}

/// Deserialises a pose from its table form.
pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Pose, D::Error> {
    from_repr(PoseIn::deserialize(d)?).map_err(serde::de::Error::custom)
}

/// Serialises a pose as `{ translation, rotation = [qx, qy, qz, qw] }`.
pub fn serialize<S: Serializer>(pose: &Pose, s: S) -> Result<S::Ok, S::Error> {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    PoseOut {
        translation: [t.x, t.y, t.z],
        rotation: [q.i, q.j, q.k, q.w],
    }
    .serialize(s)
}

/// The identity pose (serde default of an optional pose).
pub fn identity() -> Pose {
    Pose::identity()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_and_quaternion_agree() {
        // A yaw of 90° about z is the quaternion [0, 0, sin 45°, cos 45°].
        let s = std::f64::consts::FRAC_1_SQRT_2;
        let a = from_repr(PoseIn {
            translation: [1.0, 2.0, 3.0],
            rotation: None,
            rpy: Some([0.0, 0.0, std::f64::consts::FRAC_PI_2]),
        })
        .unwrap();
        let b = from_repr(PoseIn {
            translation: [1.0, 2.0, 3.0],
            rotation: Some([0.0, 0.0, s, s]),
            rpy: None,
        })
        .unwrap();
        assert!((a.rotation.angle_to(&b.rotation)).abs() < 1e-12);
        let p = a * nalgebra::Point3::new(1.0, 0.0, 0.0);
        assert!(
            (p.x - 1.0).abs() < 1e-12 && (p.y - 3.0).abs() < 1e-12,
            "{p:?}"
        );
    }

    #[test]
    fn bad_poses_are_refused() {
        let both = PoseIn {
            translation: [0.0; 3],
            rotation: Some([0.0, 0.0, 0.0, 1.0]),
            rpy: Some([0.0; 3]),
        };
        assert!(from_repr(both).unwrap_err().contains("not both"));
        let nan = PoseIn {
            translation: [f64::NAN, 0.0, 0.0],
            rotation: None,
            rpy: None,
        };
        assert!(from_repr(nan).is_err());
        let not_unit = PoseIn {
            translation: [0.0; 3],
            rotation: Some([0.0, 0.0, 0.0, 2.0]),
            rpy: None,
        };
        assert!(from_repr(not_unit).is_err());
    }
}
