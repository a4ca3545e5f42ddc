//! The rendered camera: pinhole intrinsics and the optical frame's pose (paper §"Point Cloud
//! representation": X = (u − c_x) z / f_x, Y = (v − c_y) z / f_y, Z = z, read backwards: the ray
//! of pixel (u, v) has the optical-frame direction ((u_c − c_x)/f_x, (v_c − c_y)/f_y, 1)).
//!
//! Pixel (u, v) covers the square [u, u + 1) × [v, v + 1) of the continuous image plane, so its
//! centre is (u + [`PIXEL_CENTRE`], v + [`PIXEL_CENTRE`]) with `PIXEL_CENTRE = 0.5`. Note that
//! OpenCV / ROS put pixel centres on integer coordinates instead (guider_core's
//! `Intrinsics::reproject(u, v, z)` is that convention); reprojecting a rendered pixel with integer
//! (u, v) is therefore biased by half a pixel (0.5 z / f ≈ 0.8 mm at 1 m with f = 615 px).

use guider_core::vision::{Intrinsics, Pose};
use nalgebra::{Matrix3, Point3, Rotation3, UnitQuaternion, Vector3};

use crate::error::RenderError;

/// Offset from a pixel's integer index to the point its ray passes through (px).
pub const PIXEL_CENTRE: f64 = 0.5;

/// Largest accepted focal length and |principal point coordinate| (px).
pub const MAX_PIXELS: f64 = 1e6;

/// Largest accepted image side (px).
pub const MAX_IMAGE_SIDE: u32 = 16_384;

/// D435i-like colour-camera intrinsics at 640 × 480: f_x = f_y = 615.0 px, c_x = 320.0 px,
/// c_y = 240.0 px (horizontal field of view 2 atan(320 / 615) = 55.0°, vertical 42.6°).
///
/// The focal length is what RealSense D435i units report for their colour stream at 640 × 480
/// (`camera_info` K ≈ [615, 0, 320±5; 0, 615, 240±5; 0, 0, 1]: the 1280 × 720 stream's f ≈ 922 px
/// scaled by 2/3 after the 4:3 crop); the principal point is put at the image centre. Depth is
/// rendered aligned to this colour camera, as the RealSense driver's `aligned_depth_to_color`.
pub fn d435i_640x480() -> Intrinsics {
    Intrinsics {
        width: 640,
        height: 480,
        fx: 615.0,
        fy: 615.0,
        cx: 320.0,
        cy: 240.0,
    }
}

/// A pinhole camera placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Pinhole intrinsics and image size.
    pub intrinsics: Intrinsics,
    /// The optical frame (x right, y down, z forward) in the world frame: `p_world = pose · p_cam`.
    pub pose: Pose,
}

impl Camera {
    /// Checks the intrinsics (focal lengths in [1, [`MAX_PIXELS`]] px, principal point within
    /// ±[`MAX_PIXELS`] px, image sides ≤ [`MAX_IMAGE_SIDE`]) and the pose (translation within
    /// ±[`crate::MAX_COORDINATE`] m, unit quaternion); NaN fails.
    pub fn validate(&self) -> Result<(), RenderError> {
        let k = &self.intrinsics;
        let bad = |msg: String| Err(RenderError::Camera(msg));
        let focal = |f: f64| (1.0..=MAX_PIXELS).contains(&f);
        if !(focal(k.fx) && focal(k.fy)) {
            return bad(format!(
                "focal lengths must lie in [1, {MAX_PIXELS}] px, found fx = {}, fy = {}",
                k.fx, k.fy
            ));
        }
        let centre = |c: f64| (-MAX_PIXELS..=MAX_PIXELS).contains(&c);
        if !(centre(k.cx) && centre(k.cy)) {
            return bad(format!(
                "principal point must lie within ±{MAX_PIXELS} px, found ({}, {})",
                k.cx, k.cy
            ));
        }
        if k.width > MAX_IMAGE_SIDE || k.height > MAX_IMAGE_SIDE {
            return bad(format!(
                "image {} × {} exceeds {MAX_IMAGE_SIDE} px per side",
                k.width, k.height
            ));
        }
        crate::scene::pose_is_finite(&self.pose).map_err(RenderError::Camera)
    }

    /// The ray through the continuous image point (u, v): its origin (the optical centre, world
    /// frame), its unit direction in the world frame and the optical-frame z component of that unit
    /// direction (depth along the optical axis = ray length × this component).
    pub fn ray(&self, u: f64, v: f64) -> (Point3<f64>, Vector3<f64>, f64) {
        let k = &self.intrinsics;
        let d = Vector3::new((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
        let d = d / d.norm();
        let origin = Point3::from(self.pose.translation.vector);
        (origin, self.pose.rotation * d, d.z)
    }

    /// Projects a world point to continuous image coordinates (pixel (u, v) covers
    /// [u, u + 1) × [v, v + 1)); `None` at or behind the camera.
    pub fn project(&self, p_world: [f64; 3]) -> Option<[f64; 2]> {
        let p = self.pose.inverse() * Point3::from(p_world);
        self.intrinsics.project([p.x, p.y, p.z])
    }
}

/// The optical-frame pose of a camera at `eye` looking at `target`, with the image's "up"
/// (−y_optical) as close to `up` as possible: z = (target − eye)/‖·‖, x = z × up / ‖·‖, y = z × x.
///
/// Errors when `eye` and `target` coincide, when a vector is not finite, or when `up` is parallel
/// to the viewing direction (to look straight down, give the world direction that should point to
/// the top of the image, e.g. `[1, 0, 0]`).
///
/// # Example
/// ```
/// # use guider_render::look_at;
/// // A camera 1 m above the origin looking down, image top towards +x.
/// let pose = look_at([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]).unwrap();
/// let forward = pose.rotation * nalgebra::Vector3::z();
/// assert!((forward.z + 1.0).abs() < 1e-12);
/// ```
pub fn look_at(eye: [f64; 3], target: [f64; 3], up: [f64; 3]) -> Result<Pose, RenderError> {
    let all = eye.iter().chain(&target).chain(&up);
    if !all.into_iter().all(|v| v.is_finite()) {
        return Err(RenderError::Camera(
            "look_at: eye, target and up must be finite".into(),
        ));
    }
    let f = Vector3::from(target) - Vector3::from(eye);
    let fl = f.norm();
    if fl < 1e-9 {
        return Err(RenderError::Camera(
            "look_at: eye and target coincide".into(),
        ));
    }
    let z = f / fl;
    let up = Vector3::from(up);
    let ul = up.norm();
    // ‖z × û‖ = sin of the angle between the view and `up`.
    let x = if ul > 1e-12 {
        z.cross(&(up / ul))
    } else {
        Vector3::zeros()
    };
    let xl = x.norm();
    if xl < 1e-9 {
        return Err(RenderError::Camera(
            "look_at: `up` is zero or parallel to the viewing direction".into(),
        ));
    }
    let x = x / xl;
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Ok(Pose::from_parts(
        nalgebra::Translation3::from(Vector3::from(eye)),
        UnitQuaternion::from_rotation_matrix(&r),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn look_at_matches_the_ros_convention() {
        // Looking along world +x with z up: optical x → world −y, optical y → world −z (the same
        // camera as guider_core's pose_from_ros test).
        let p = look_at([1.0, 0.0, 0.5], [3.0, 0.0, 0.5], [0.0, 0.0, 1.0]).unwrap();
        let x = p.rotation * Vector3::x();
        let y = p.rotation * Vector3::y();
        assert!((x - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-12, "{x}");
        assert!((y - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12, "{y}");
        assert!(look_at([0.0; 3], [0.0; 3], [0.0, 0.0, 1.0]).is_err());
        assert!(look_at([0.0, 0.0, 1.0], [0.0; 3], [0.0, 0.0, 1.0]).is_err());
        assert!(look_at([f64::NAN, 0.0, 1.0], [0.0; 3], [1.0, 0.0, 0.0]).is_err());
    }

    #[test]
    fn centre_ray_and_validation() {
        let cam = Camera {
            intrinsics: d435i_640x480(),
            pose: look_at([0.0, 0.0, 1.0], [0.0; 3], [1.0, 0.0, 0.0]).unwrap(),
        };
        assert!(cam.validate().is_ok());
        let (o, d, dz) = cam.ray(320.0, 240.0);
        assert!((o.z - 1.0).abs() < 1e-12 && (d.z + 1.0).abs() < 1e-12 && dz == 1.0);
        // The image top (v < c_y) looks towards +x: ray through (320, 0) has x > 0.
        let (_, d, dz) = cam.ray(320.0, 0.0);
        assert!(d.x > 0.0);
        // dz = 1/√(1 + (240/615)²) = 0.93093.
        assert!((dz - 1.0 / (1.0f64 + (240.0f64 / 615.0).powi(2)).sqrt()).abs() < 1e-12);
        let mut bad = cam.clone();
        bad.intrinsics.fx = 0.0;
        assert!(bad.validate().is_err());
        bad.intrinsics.fx = f64::NAN;
        assert!(bad.validate().is_err());
        let mut big = cam;
        big.intrinsics.width = MAX_IMAGE_SIDE + 1;
        assert!(big.validate().is_err());
    }

    proptest! {
        #[test]
        fn target_projects_to_the_principal_point(
            eye in prop::array::uniform3(-3.0f64..3.0),
            target in prop::array::uniform3(-3.0f64..3.0),
        ) {
            let dist = (Vector3::from(eye) - Vector3::from(target)).norm();
            prop_assume!(dist > 0.1);
            let Ok(pose) = look_at(eye, target, [0.0, 0.0, 1.0]) else {
                // Only a view (nearly) parallel to `up` may be refused.
                let f = (Vector3::from(target) - Vector3::from(eye)) / dist;
                prop_assert!(f.z.abs() > 1.0 - 1e-9);
                return Ok(());
            };
            let r = pose.rotation.to_rotation_matrix();
            prop_assert!((r.matrix().determinant() - 1.0).abs() < 1e-9);
            let cam = Camera { intrinsics: d435i_640x480(), pose };
            let uv = cam.project(target).unwrap();
            prop_assert!((uv[0] - 320.0).abs() < 1e-6 && (uv[1] - 240.0).abs() < 1e-6);
            // The image's up (−y) never points down in the world.
            prop_assert!((pose.rotation * -Vector3::y()).z >= -1e-12);
        }
    }
}
