//! Image-side data types shared by the manipulation-phase plugins: pinhole intrinsics, depth and
//! colour images, float maps and binary masks over the image, and rigid poses.
//!
//! Images are row-major with row 0 at the top (v grows downward), as in ROS `sensor_msgs/Image`;
//! pixel (u, v) has index `v · width + u`. Depth is 16-bit millimetres with 0 = no reading (the
//! RealSense / ROS `16UC1` convention). Camera frames are optical frames (x right, y down,
//! z forward).

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};

/// A rigid transform, e.g. the camera optical frame in the base frame: `p_base = R p_cam + t`.
pub type Pose = Isometry3<f64>;

/// A pose from ROS-order components (`rotation` is `[qx, qy, qz, qw]`). The quaternion must be
/// finite and of unit norm within 1e-3 (it is then normalised).
pub fn pose_from_ros(translation: [f64; 3], rotation: [f64; 4]) -> Result<Pose, String> {
    if !translation
        .iter()
        .chain(rotation.iter())
        .all(|v| v.is_finite())
    {
        return Err("translation and rotation must be finite".into());
    }
    let [x, y, z, w] = rotation;
    let q = Quaternion::new(w, x, y, z);
    let n = q.norm();
    if (n - 1.0).abs() > 1e-3 {
        return Err(format!(
            "rotation [qx, qy, qz, qw] must be a unit quaternion, its norm is {n}"
        ));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(translation[0], translation[1], translation[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}

/// Pinhole intrinsics (f_x, f_y, c_x, c_y in pixels) of a `width × height` image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Focal length f_x (px).
    pub fx: f64,
    /// Focal length f_y (px).
    pub fy: f64,
    /// Principal point c_x (px).
    pub cx: f64,
    /// Principal point c_y (px).
    pub cy: f64,
}

impl Intrinsics {
    /// Depth reprojection: `X = (u − c_x) z / f_x`, `Y = (v − c_y) z / f_y`, `Z = z`
    /// (paper §"Point Cloud representation").
    #[inline]
    pub fn reproject(&self, u: f64, v: f64, z: f64) -> [f64; 3] {
        [(u - self.cx) * z / self.fx, (v - self.cy) * z / self.fy, z]
    }

    /// Projection `u = f_x X / Z + c_x`, `v = f_y Y / Z + c_y` (paper §"Saliency from FastSAM");
    /// `None` for points at or behind the camera.
    #[inline]
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        (p[2] > 0.0).then(|| {
            [
                self.fx * p[0] / p[2] + self.cx,
                self.fy * p[1] / p[2] + self.cy,
            ]
        })
    }

    /// Number of pixels.
    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// A 16-bit depth image in millimetres, 0 = no reading.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Depth per pixel (mm), row-major, top row first.
    pub mm: Vec<u16>,
}

impl DepthImage {
    /// Depth at (u, v) in metres, `None` where there is no reading.
    #[inline]
    pub fn metres(&self, u: u32, v: u32) -> Option<f64> {
        let d = self.mm[v as usize * self.width as usize + u as usize];
        (d > 0).then(|| d as f64 / 1000.0)
    }
}

/// An 8-bit RGB image.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbImage {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Colour per pixel, row-major, top row first.
    pub data: Vec<[u8; 3]>,
}

/// A float map over the image (a saliency map, a probability field), row-major, top row first.
#[derive(Debug, Clone, PartialEq)]
pub struct FloatMap {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// One value per pixel.
    pub data: Vec<f32>,
}

impl FloatMap {
    /// A map filled with `v`.
    pub fn filled(width: u32, height: u32, v: f32) -> Self {
        Self {
            width,
            height,
            data: vec![v; width as usize * height as usize],
        }
    }
}

/// A binary mask over the image, row-major, top row first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mask {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// One flag per pixel.
    pub data: Vec<bool>,
}

impl Mask {
    /// An all-false mask.
    pub fn empty(width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            data: vec![false; width as usize * height as usize],
        }
    }
    /// Number of set pixels.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&b| b).count()
    }
    /// Whether (u, v) is set (false outside the image).
    #[inline]
    pub fn get(&self, u: i64, v: i64) -> bool {
        u >= 0
            && v >= 0
            && u < self.width as i64
            && v < self.height as i64
            && self.data[v as usize * self.width as usize + u as usize]
    }
}

/// Transforms a point by a pose.
#[inline]
pub fn transform(pose: &Pose, p: [f64; 3]) -> [f64; 3] {
    let q = pose * Point3::new(p[0], p[1], p[2]);
    [q.x, q.y, q.z]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reprojection_inverts_projection() {
        let k = Intrinsics {
            width: 640,
            height: 480,
            fx: 615.0,
            fy: 615.0,
            cx: 320.0,
            cy: 240.0,
        };
        let p = k.reproject(400.0, 100.0, 0.8);
        assert!((p[0] - 80.0 * 0.8 / 615.0).abs() < 1e-12);
        let uv = k.project(p).unwrap();
        assert!((uv[0] - 400.0).abs() < 1e-9 && (uv[1] - 100.0).abs() < 1e-9);
        assert!(k.project([0.0, 0.0, -1.0]).is_none());
    }

    #[test]
    fn ros_pose_maps_camera_to_base() {
        // Camera looking along base +x: optical z → base x, optical x → base −y, optical y → base −z.
        let s = 0.5f64;
        let pose = pose_from_ros([1.0, 0.0, 0.5], [-s, s, -s, s]).unwrap();
        let p = transform(&pose, [0.0, 0.0, 2.0]);
        assert!(
            (p[0] - 3.0).abs() < 1e-12 && p[1].abs() < 1e-12 && (p[2] - 0.5).abs() < 1e-12,
            "{p:?}"
        );
        let p = transform(&pose, [1.0, 0.0, 0.0]);
        assert!((p[1] + 1.0).abs() < 1e-12, "{p:?}");
        assert!(pose_from_ros([0.0; 3], [0.0, 0.0, 0.0, 2.0]).is_err());
    }
}
