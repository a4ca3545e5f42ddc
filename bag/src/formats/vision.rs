//! Readers and writers for the manipulation phase's image-side files (paper §"Point Cloud
//! representation": the intrinsics (f_x, f_y, c_x, c_y) "are read directly from the accompanying
//! /camera_info message"; §"Scene Acquisition": per-view depth and camera-to-base pose T_i).
//!
//! - Camera info: the ROS `camera_calibration_parsers` YAML (`image_width`, `image_height`,
//!   `camera_name`, `camera_matrix {rows, cols, data}`, `distortion_model`,
//!   `distortion_coefficients`, `rectification_matrix`, `projection_matrix`). Only the image size and
//!   `camera_matrix` are read; distortion is ignored (the paper's pinhole model has none).
//! - Depth: 16-bit grayscale PNG in millimetres, 0 = no reading (RealSense / ROS `16UC1`).
//! - Colour: 8-bit RGB PNG (RGBA is accepted and its alpha dropped).
//! - Pose: JSON `{"translation": [x, y, z], "rotation": [qx, qy, qz, qw]}`, the camera's optical
//!   frame in the base frame (`p_base = R p_cam + t`), quaternion in ROS order.
//!
//! Every reader error names the file, the line when there is one, and what was expected.

use std::io;
use std::path::Path;

use guider_core::vision::{pose_from_ros, DepthImage, Intrinsics, Pose, RgbImage};
use image::{ColorType, DynamicImage, ImageBuffer, ImageDecoder, Luma, Rgb};
use serde::Deserialize;

use super::text::InputError;

fn err(file: &Path, line: Option<u64>, msg: impl Into<String>) -> InputError {
    InputError {
        file: file.to_path_buf(),
        line,
        msg: msg.into(),
    }
}

/// 1-based line of the first line whose text (after indentation) starts with `prefix`.
fn line_starting(text: &str, prefix: &str) -> Option<u64> {
    text.lines()
        .position(|l| l.trim_start().starts_with(prefix))
        .map(|i| i as u64 + 1)
}

/// A parser message without its trailing " at line L column C" (the line goes in front of the
/// message, the column is kept in parentheses).
fn strip_position(msg: String, column: usize) -> String {
    match msg.rsplit_once(" at line ") {
        Some((head, tail)) if tail.contains(" column ") => format!("{head} (column {column})"),
        _ => msg,
    }
}

/// 1-based line on which `needle` first occurs.
fn line_of(text: &str, needle: &str) -> Option<u64> {
    text.find(needle)
        .map(|at| text[..at].bytes().filter(|&b| b == b'\n').count() as u64 + 1)
}

// ---------------------------------------------------------------------------------------------
// Camera info

/// The largest focal length accepted (px).
pub const MAX_FOCAL_PX: f64 = 1e6;

const CAMERA_KEYS: &str = "a ROS camera_info YAML (image_width, image_height, camera_matrix {rows: 3, cols: 3, data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]}, ...)";

#[derive(Deserialize)]
struct CameraInfoYaml {
    image_width: Option<i64>,
    image_height: Option<i64>,
    camera_matrix: Option<MatrixYaml>,
}

#[derive(Deserialize)]
struct MatrixYaml {
    rows: Option<i64>,
    cols: Option<i64>,
    data: Option<Vec<f64>>,
}

#[derive(Deserialize)]
struct DistortionYaml {
    distortion_model: Option<String>,
    distortion_coefficients: Option<MatrixYaml>,
}

/// What a camera-info file says that guider's pinhole reprojection ignores: a distortion model
/// other than `plumb_bob` / `rational_polynomial`, or coefficients that are not (about) zero. The
/// images are then taken as rectified, which they are not; the warning says so (the file still
/// loads: many drivers publish small coefficients for rectified streams). Empty when the file
/// says nothing of distortion or cannot be read (its loader reports that).
pub fn camera_info_warnings(path: &Path) -> Vec<String> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Vec::new();
    };
    let Ok(Some(y)) = serde_norway::from_str::<Option<DistortionYaml>>(&text) else {
        return Vec::new();
    };
    let model = y.distortion_model.unwrap_or_default();
    let coeffs = y
        .distortion_coefficients
        .and_then(|m| m.data)
        .unwrap_or_default();
    let mut w = Vec::new();
    if !model.is_empty() && !["plumb_bob", "rational_polynomial"].contains(&model.as_str()) {
        w.push(format!(
            "{}: distortion_model {model:?} is taken as an undistorted pinhole; guider reprojects rectified images only (rectify them, e.g. with image_proc, and pass the rectified camera_info)",
            path.display()
        ));
    }
    if let Some(c) = coeffs.iter().find(|c| c.abs() > 1e-3) {
        w.push(format!(
            "{}: distortion coefficients {coeffs:?} (e.g. {c}) are ignored; guider reprojects rectified images only (rectify them and pass the rectified camera_info)",
            path.display()
        ));
    }
    w
}

/// Loads pinhole intrinsics from a ROS `camera_calibration_parsers` YAML file.
///
/// # Errors
/// A file that cannot be read or parsed, a missing or non-positive `image_width` /
/// `image_height`, a missing `camera_matrix`, one that is not 3 × 3 with 9 values of the form
/// `[fx, 0, cx, 0, fy, cy, 0, 0, 1]`, or f_x, f_y not positive (an all-zero matrix is what ROS
/// publishes for an uncalibrated camera).
pub fn load_camera_info(path: &Path) -> Result<Intrinsics, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| err(path, None, format!("cannot read camera info YAML: {e}")))?;
    let y: Option<CameraInfoYaml> = serde_norway::from_str(&text).map_err(|e| {
        let loc = e.location();
        let msg = e
            .to_string()
            .replace("struct CameraInfoYaml", "a mapping of keys");
        let msg = match &loc {
            Some(l) => strip_position(msg, l.column()),
            None => msg,
        };
        err(
            path,
            loc.map(|l| l.line() as u64),
            format!("expected {CAMERA_KEYS}: {msg}"),
        )
    })?;
    let Some(y) = y else {
        return Err(err(
            path,
            None,
            format!("the file is empty; expected {CAMERA_KEYS}"),
        ));
    };
    let size = |key: &str, v: Option<i64>| -> Result<u32, InputError> {
        match v {
            None => Err(err(
                path,
                None,
                format!("missing key {key}; expected {CAMERA_KEYS}"),
            )),
            Some(n) if n > 0 && n <= u32::MAX as i64 => Ok(n as u32),
            Some(n) => Err(err(
                path,
                line_starting(&text, &format!("{key}:")),
                format!("{key} must be a positive number of pixels, got {n}"),
            )),
        }
    };
    let width = size("image_width", y.image_width)?;
    let height = size("image_height", y.image_height)?;
    let Some(m) = y.camera_matrix else {
        return Err(err(
            path,
            None,
            "missing key camera_matrix (the intrinsics); expected camera_matrix: {rows: 3, cols: 3, data: [fx, 0, cx, 0, fy, cy, 0, 0, 1]}",
        ));
    };
    let line = line_starting(&text, "camera_matrix:");
    let data = m.data.unwrap_or_default();
    if m.rows != Some(3) || m.cols != Some(3) || data.len() != 9 {
        let show = |v: Option<i64>| v.map_or("missing".to_string(), |n| n.to_string());
        return Err(err(
            path,
            line,
            format!(
                "camera_matrix: expected rows: 3, cols: 3 and 9 values [fx, 0, cx, 0, fy, cy, 0, 0, 1], got rows: {}, cols: {} and {} values",
                show(m.rows),
                show(m.cols),
                data.len()
            ),
        ));
    }
    if !data.iter().all(|v| v.is_finite()) {
        return Err(err(path, line, "camera_matrix: every value must be finite"));
    }
    let (fx, fy, cx, cy) = (data[0], data[4], data[2], data[5]);
    for (name, idx, v) in [("f_x", 0, fx), ("f_y", 4, fy)] {
        // 10⁶ px is a 1000 × telephoto on a 1000 px sensor: beyond it, a unit error.
        if v > MAX_FOCAL_PX {
            return Err(err(
                path,
                line,
                format!("camera_matrix: {name} = data[{idx}] = {v} px; expected at most {MAX_FOCAL_PX:e} px"),
            ));
        }
        if v <= 0.0 {
            let hint = if data.iter().all(|&d| d == 0.0) {
                " (an all-zero camera_matrix means the camera is not calibrated)"
            } else {
                ""
            };
            return Err(err(
                path,
                line,
                format!("camera_matrix: {name} = data[{idx}] must be positive, got {v}{hint}"),
            ));
        }
    }
    if data[1] != 0.0 {
        return Err(err(
            path,
            line,
            format!(
                "camera_matrix: the skew data[1] must be 0 (the pinhole model has none), got {}",
                data[1]
            ),
        ));
    }
    if data[3] != 0.0 || data[6] != 0.0 || data[7] != 0.0 || data[8] != 1.0 {
        return Err(err(
            path,
            line,
            format!(
                "camera_matrix: expected the form [fx, 0, cx, 0, fy, cy, 0, 0, 1], got {data:?}"
            ),
        ));
    }
    // A real camera's principal point lies inside its image (near the centre); one outside is
    // a matrix from another resolution or a swapped entry, and would reproject every pixel off
    // to one side.
    for (name, idx, v, size, key) in [
        ("c_x", 2, cx, width, "image_width"),
        ("c_y", 5, cy, height, "image_height"),
    ] {
        if !(0.0..=f64::from(size)).contains(&v) {
            return Err(err(
                path,
                line,
                format!("camera_matrix: the principal point {name} = data[{idx}] = {v} px lies outside the image (0 to {key} = {size} px)"),
            ));
        }
    }
    Ok(Intrinsics {
        width,
        height,
        fx,
        fy,
        cx,
        cy,
    })
}

/// Writes intrinsics as a ROS `camera_calibration_parsers` YAML file (no distortion, identity
/// rectification, `P = [K | 0]`), readable by [`load_camera_info`] and by ROS.
pub fn save_camera_info(path: &Path, k: &Intrinsics, camera_name: &str) -> io::Result<()> {
    if ![k.fx, k.fy, k.cx, k.cy].iter().all(|v| v.is_finite()) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "intrinsics must be finite",
        ));
    }
    let (fx, fy, cx, cy) = (k.fx, k.fy, k.cx, k.cy);
    let text = format!(
        "image_width: {}\nimage_height: {}\ncamera_name: {camera_name:?}\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [{fx:?}, 0.0, {cx:?}, 0.0, {fy:?}, {cy:?}, 0.0, 0.0, 1.0]\ndistortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0.0, 0.0, 0.0, 0.0, 0.0]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]\nprojection_matrix:\n  rows: 3\n  cols: 4\n  data: [{fx:?}, 0.0, {cx:?}, 0.0, 0.0, {fy:?}, {cy:?}, 0.0, 0.0, 0.0, 1.0, 0.0]\n",
        k.width, k.height
    );
    crate::atomic::write(path, text)
}

// ---------------------------------------------------------------------------------------------
// Images

/// "an 8-bit grayscale image", "a 16-bit RGB image", ...
fn describe(c: ColorType) -> String {
    let n = c.channel_count().max(1) as u16;
    let bits = c.bits_per_pixel() / n;
    let kind = match (n, c.has_alpha()) {
        (1, _) => "grayscale",
        (2, _) => "grayscale + alpha",
        (3, _) => "RGB",
        _ => "RGBA",
    };
    let article = if bits == 8 { "an" } else { "a" };
    format!("{article} {bits}-bit {kind} image")
}

/// Decodes the image file at `path` (any format `image` reads here), as `what`; a PNG whose
/// palette would panic the decoder ([`crate::png_palette`]) is refused first.
fn open_image(path: &Path, what: &str) -> Result<DynamicImage, InputError> {
    let file = std::fs::File::open(path)
        .map_err(|e| err(path, None, format!("cannot read {what}: {e}")))?;
    if let Some(problem) = crate::png_palette::palette_problem(io::BufReader::new(file))
        .map_err(|e| err(path, None, format!("cannot read {what}: {e}")))?
    {
        return Err(err(path, None, format!("expected {what}: {problem}")));
    }
    image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| err(path, None, format!("cannot read {what}: {e}")))?
        .decode()
        .map_err(|e| err(path, None, format!("expected {what}: {e}")))
}

/// Loads a depth image: a 16-bit grayscale PNG in millimetres, 0 = no reading.
///
/// # Errors
/// A file that cannot be read or decoded, or an image of any other pixel type (an 8-bit PNG is
/// usually a visualisation, not the depth itself).
pub fn load_depth_png(path: &Path) -> Result<DepthImage, InputError> {
    const WHAT: &str = "a 16-bit grayscale PNG depth image in millimetres";
    // The pixel type is checked from the header, before decoding: decoding an image of another
    // type only to refuse it took seconds and 0.5 GB for a 650-byte JPEG declaring a large size.
    let decoder = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| err(path, None, format!("cannot read {WHAT}: {e}")))?
        .into_decoder()
        .map_err(|e| err(path, None, format!("expected {WHAT}: {e}")))?;
    let color = decoder.color_type();
    if color != ColorType::L16 {
        return Err(err(
            path,
            None,
            format!("expected {WHAT}, found {}", describe(color)),
        ));
    }
    // As `ImageReader::decode` does: the default allocation limit (512 MiB) for the pixels.
    let decoded = image::Limits::default()
        .reserve(decoder.total_bytes())
        .and_then(|()| DynamicImage::from_decoder(decoder))
        .map_err(|e| err(path, None, format!("expected {WHAT}: {e}")))?;
    match decoded {
        DynamicImage::ImageLuma16(b) => Ok(DepthImage {
            width: b.width(),
            height: b.height(),
            mm: b.into_raw(),
        }),
        other => Err(err(
            path,
            None,
            format!("expected {WHAT}, found {}", describe(other.color())),
        )),
    }
}

/// Writes a depth image as a 16-bit grayscale PNG (mm).
pub fn save_depth_png(path: &Path, depth: &DepthImage) -> io::Result<()> {
    let buf: ImageBuffer<Luma<u16>, Vec<u16>> =
        ImageBuffer::from_raw(depth.width, depth.height, depth.mm.clone()).ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "depth image {}×{} needs {} values, has {}",
                    depth.width,
                    depth.height,
                    depth.width as u64 * depth.height as u64,
                    depth.mm.len()
                ),
            )
        })?;
    crate::atomic::save_png(path, &buf)
}

/// Loads an 8-bit RGB PNG (an RGBA image is accepted and its alpha dropped).
///
/// # Errors
/// A file that cannot be read or decoded, or an image of any other pixel type.
pub fn load_rgb_png(path: &Path) -> Result<RgbImage, InputError> {
    const WHAT: &str = "an 8-bit RGB or RGBA PNG image";
    let (width, height, data) = match open_image(path, WHAT)? {
        DynamicImage::ImageRgb8(b) => (
            b.width(),
            b.height(),
            b.pixels().map(|p| p.0).collect::<Vec<_>>(),
        ),
        DynamicImage::ImageRgba8(b) => (
            b.width(),
            b.height(),
            b.pixels().map(|p| [p.0[0], p.0[1], p.0[2]]).collect(),
        ),
        other => {
            return Err(err(
                path,
                None,
                format!("expected {WHAT}, found {}", describe(other.color())),
            ))
        }
    };
    Ok(RgbImage {
        width,
        height,
        data,
    })
}

/// Writes an 8-bit RGB PNG.
pub fn save_rgb_png(path: &Path, img: &RgbImage) -> io::Result<()> {
    let raw: Vec<u8> = img.data.iter().flatten().copied().collect();
    let buf: ImageBuffer<Rgb<u8>, Vec<u8>> = ImageBuffer::from_raw(img.width, img.height, raw)
        .ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!(
                    "RGB image {}×{} needs {} pixels, has {}",
                    img.width,
                    img.height,
                    img.width as u64 * img.height as u64,
                    img.data.len()
                ),
            )
        })?;
    crate::atomic::save_png(path, &buf)
}

// ---------------------------------------------------------------------------------------------
// Poses

const POSE_FORM: &str =
    "a pose {\"translation\": [x, y, z], \"rotation\": [qx, qy, qz, qw]} (camera optical frame in the base frame)";

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseJson {
    translation: [f64; 3],
    rotation: [f64; 4],
}

/// Loads a pose file `{"translation": [x, y, z], "rotation": [qx, qy, qz, qw]}`.
///
/// # Errors
/// A file that cannot be read, is not such a JSON object (unknown keys are refused), or whose
/// rotation is not a unit quaternion (norm within 1e-3 of 1).
pub fn load_pose_json(path: &Path) -> Result<Pose, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| err(path, None, format!("cannot read pose JSON: {e}")))?;
    let p: PoseJson = serde_json::from_str(&text).map_err(|e| {
        let line = (e.line() > 0).then_some(e.line() as u64);
        let msg = match line {
            Some(_) => strip_position(e.to_string(), e.column()),
            None => e.to_string(),
        };
        err(path, line, format!("expected {POSE_FORM}: {msg}"))
    })?;
    if !p
        .translation
        .iter()
        .all(|v| v.abs() <= super::text::MAX_MAGNITUDE)
    {
        return Err(err(
            path,
            line_of(&text, "\"translation\""),
            format!(
                "translation {:?}; expected at most {:e} m per coordinate",
                p.translation,
                super::text::MAX_MAGNITUDE
            ),
        ));
    }
    pose_from_ros(p.translation, p.rotation)
        .map_err(|m| err(path, line_of(&text, "\"rotation\""), m))
}

/// Writes a pose file `{"translation": [x, y, z], "rotation": [qx, qy, qz, qw]}`.
pub fn save_pose_json(path: &Path, pose: &Pose) -> io::Result<()> {
    let t = pose.translation.vector;
    let q = pose.rotation;
    let t = [t.x, t.y, t.z];
    let r = [q.i, q.j, q.k, q.w];
    if !t.iter().chain(&r).all(|v| v.is_finite()) {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "pose must be finite",
        ));
    }
    let text = format!(
        "{{\n  \"translation\": {},\n  \"rotation\": {}\n}}\n",
        serde_json::to_string(&t).map_err(io::Error::other)?,
        serde_json::to_string(&r).map_err(io::Error::other)?
    );
    crate::atomic::write(path, text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    const ROS_CAMERA: &str = "image_width: 640
image_height: 480
camera_name: d435i_color
camera_matrix:
  rows: 3
  cols: 3
  data: [615.5, 0, 320.25, 0, 616, 240.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.01, -0.02, 0, 0, 0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [615.5, 0, 320.25, 0, 0, 616, 240.5, 0, 0, 0, 1, 0]
";

    fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> PathBuf {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn camera_err(text: &str) -> InputError {
        let dir = tempfile::tempdir().unwrap();
        let p = write(&dir, "cam.yaml", text);
        let e = load_camera_info(&p).unwrap_err();
        assert_eq!(e.file, p);
        e
    }

    #[test]
    fn ros_camera_info_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(&dir, "cam.yaml", ROS_CAMERA);
        let k = load_camera_info(&p).unwrap();
        assert_eq!(
            k,
            Intrinsics {
                width: 640,
                height: 480,
                fx: 615.5,
                fy: 616.0,
                cx: 320.25,
                cy: 240.5
            }
        );
        // Only the size and camera_matrix are required.
        let p = write(
            &dir,
            "min.yaml",
            "image_width: 4\nimage_height: 3\ncamera_matrix: {rows: 3, cols: 3, data: [2, 0, 1.5, 0, 2, 1, 0, 0, 1]}\n",
        );
        assert_eq!(load_camera_info(&p).unwrap().cx, 1.5);
        // What we write, we read.
        let p2 = dir.path().join("saved.yaml");
        save_camera_info(&p2, &k, "cam").unwrap();
        assert_eq!(load_camera_info(&p2).unwrap(), k);
    }

    #[test]
    fn camera_matrix_errors_name_its_line() {
        let e = camera_err(&ROS_CAMERA.replace(
            "rows: 3\n  cols: 3\n  data: [615.5",
            "rows: 2\n  cols: 3\n  data: [615.5",
        ));
        assert_eq!(e.line, Some(4));
        assert!(
            e.msg
                .starts_with("camera_matrix: expected rows: 3, cols: 3 and 9 values"),
            "{}",
            e.msg
        );
        assert!(
            e.msg.contains("got rows: 2, cols: 3 and 9 values"),
            "{}",
            e.msg
        );
        let e = camera_err(&ROS_CAMERA.replace("240.5, 0, 0, 1]\ndist", "240.5, 0, 0]\ndist"));
        assert!(e.msg.contains("and 8 values"), "{}", e.msg);
        assert_eq!(e.line, Some(4));
        let e = camera_err("image_width: 4\nimage_height: 3\ncamera_matrix:\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n");
        assert!(
            e.msg.contains("got rows: missing, cols: missing"),
            "{}",
            e.msg
        );
        let e = camera_err(&ROS_CAMERA.replace(
            "[615.5, 0, 320.25, 0, 616, 240.5",
            "[-615.5, 0, 320.25, 0, 616, 240.5",
        ));
        assert!(
            e.msg.contains("f_x = data[0] must be positive, got -615.5"),
            "{}",
            e.msg
        );
        let e = camera_err(&ROS_CAMERA.replace(
            "[615.5, 0, 320.25, 0, 616, 240.5, 0, 0, 1]",
            "[0, 0, 0, 0, 0, 0, 0, 0, 0]",
        ));
        assert!(
            e.msg.contains("f_x = data[0] must be positive, got 0"),
            "{}",
            e.msg
        );
        assert!(e.msg.contains("not calibrated"), "{}", e.msg);
        let e =
            camera_err(&ROS_CAMERA.replace("[615.5, 0, 320.25, 0, 616", "[615.5, 0, 320.25, 0, 0"));
        assert!(e.msg.contains("f_y = data[4]"), "{}", e.msg);
        let e = camera_err(&ROS_CAMERA.replace("[615.5, 0, 320.25", "[615.5, 0.5, 320.25"));
        assert!(e.msg.contains("skew"), "{}", e.msg);
        let e = camera_err(&ROS_CAMERA.replace("240.5, 0, 0, 1]\ndist", "240.5, 0, 0, 2]\ndist"));
        assert!(e.msg.contains("expected the form"), "{}", e.msg);
        let e = camera_err(&ROS_CAMERA.replace("[615.5, 0, 320.25", "[.nan, 0, 320.25"));
        assert!(e.msg.contains("finite"), "{}", e.msg);
    }

    #[test]
    fn camera_file_structure_errors() {
        let no_k = "image_width: 640\nimage_height: 480\ndistortion_model: plumb_bob\n";
        let e = camera_err(no_k);
        assert!(e.msg.starts_with("missing key camera_matrix"), "{}", e.msg);
        let e = camera_err(&ROS_CAMERA.replace("image_width: 640\n", ""));
        assert!(e.msg.starts_with("missing key image_width"), "{}", e.msg);
        let e = camera_err(&ROS_CAMERA.replace("image_height: 480", "image_height: 0"));
        assert_eq!(e.line, Some(2));
        assert!(
            e.msg
                .contains("image_height must be a positive number of pixels, got 0"),
            "{}",
            e.msg
        );
        let e = camera_err(&ROS_CAMERA.replace("image_width: 640", "image_width: wide"));
        assert_eq!(e.line, Some(1));
        assert!(
            e.msg.contains("expected a ROS camera_info YAML"),
            "{}",
            e.msg
        );
        assert!(e.msg.ends_with("expected i64 (column 14)"), "{}", e.msg);
        let e = camera_err("image_width: 640\nimage_height: [480\n");
        assert!(e.line.is_some(), "{e}");
        let e = camera_err("");
        assert!(e.msg.contains("empty"), "{}", e.msg);
        let e = camera_err("- 1\n- 2\n");
        assert!(
            e.msg.contains("expected a ROS camera_info YAML"),
            "{}",
            e.msg
        );
        let e = load_camera_info(Path::new("/nonexistent/cam.yaml")).unwrap_err();
        assert!(
            e.msg.starts_with("cannot read camera info YAML"),
            "{}",
            e.msg
        );
        assert_eq!(
            e.to_string().split(':').next(),
            Some("/nonexistent/cam.yaml")
        );
    }

    /// Found by fuzzing (`fuzz/crashes/depth_png/`, docs/reliability.md): a 650-byte JPEG whose
    /// header declares a large image was decoded in full (7 s, 0.5 GB) only to be refused as
    /// 8-bit; its pixel type is now refused from the header.
    #[test]
    fn a_jpeg_declaring_a_large_size_is_refused_before_decoding() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("depth.png");
        std::fs::write(
            &p,
            include_bytes!("../../../fuzz/crashes/depth_png/jpeg_large_size_hang_2"),
        )
        .unwrap();
        let e = load_depth_png(&p).unwrap_err();
        assert_eq!(
            e.msg,
            "expected a 16-bit grayscale PNG depth image in millimetres, found an 8-bit RGB image"
        );
    }

    #[test]
    fn depth_png_round_trip_and_errors() {
        let dir = tempfile::tempdir().unwrap();
        let d = DepthImage {
            width: 3,
            height: 2,
            mm: vec![0, 1, 1000, 65535, 300, 42],
        };
        let p = dir.path().join("d.png");
        save_depth_png(&p, &d).unwrap();
        assert_eq!(load_depth_png(&p).unwrap(), d);
        // An 8-bit PNG is refused with what was expected.
        let p8 = dir.path().join("d8.png");
        image::GrayImage::from_raw(2, 2, vec![0, 10, 20, 30])
            .unwrap()
            .save(&p8)
            .unwrap();
        let e = load_depth_png(&p8).unwrap_err();
        assert_eq!(e.file, p8);
        assert_eq!(
            e.msg,
            "expected a 16-bit grayscale PNG depth image in millimetres, found an 8-bit grayscale image"
        );
        let prgb = dir.path().join("rgb.png");
        image::RgbImage::new(2, 2).save(&prgb).unwrap();
        let e = load_depth_png(&prgb).unwrap_err();
        assert!(e.msg.ends_with("found an 8-bit RGB image"), "{}", e.msg);
        let pj = write(&dir, "junk.png", "not a png");
        let e = load_depth_png(&pj).unwrap_err();
        assert!(
            e.msg.starts_with("expected a 16-bit grayscale PNG"),
            "{}",
            e.msg
        );
        let e = load_depth_png(&dir.path().join("missing.png")).unwrap_err();
        assert!(e.msg.starts_with("cannot read"), "{}", e.msg);
        let bad = DepthImage {
            width: 3,
            height: 2,
            mm: vec![0; 5],
        };
        assert!(save_depth_png(&dir.path().join("bad.png"), &bad).is_err());
    }

    #[test]
    fn rgb_png_round_trip_alpha_and_errors() {
        let dir = tempfile::tempdir().unwrap();
        let img = RgbImage {
            width: 2,
            height: 1,
            data: vec![[1, 2, 3], [250, 128, 0]],
        };
        let p = dir.path().join("c.png");
        save_rgb_png(&p, &img).unwrap();
        assert_eq!(load_rgb_png(&p).unwrap(), img);
        let pa = dir.path().join("a.png");
        image::RgbaImage::from_raw(2, 1, vec![1, 2, 3, 0, 250, 128, 0, 255])
            .unwrap()
            .save(&pa)
            .unwrap();
        assert_eq!(load_rgb_png(&pa).unwrap(), img);
        let p16 = dir.path().join("d16.png");
        save_depth_png(
            &p16,
            &DepthImage {
                width: 1,
                height: 1,
                mm: vec![7],
            },
        )
        .unwrap();
        let e = load_rgb_png(&p16).unwrap_err();
        assert_eq!(
            e.msg,
            "expected an 8-bit RGB or RGBA PNG image, found a 16-bit grayscale image"
        );
        let pg = dir.path().join("g.png");
        image::GrayImage::new(1, 1).save(&pg).unwrap();
        assert!(load_rgb_png(&pg)
            .unwrap_err()
            .msg
            .ends_with("found an 8-bit grayscale image"));
        let bad = RgbImage {
            width: 2,
            height: 2,
            data: vec![[0; 3]],
        };
        assert!(save_rgb_png(&dir.path().join("bad.png"), &bad).is_err());
    }

    /// Found by fuzzing (`fuzz/crashes/rgb_png/`): an indexed PNG whose PLTE chunk is not a whole
    /// number of 3-byte entries panicked png's palette expansion.
    #[test]
    fn an_indexed_png_with_a_ragged_palette_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("p.png");
        std::fs::write(
            &p,
            crate::png_palette::tests::indexed_png(&[9, 8, 7, 1, 2, 3]),
        )
        .unwrap();
        assert_eq!(load_rgb_png(&p).unwrap().data, vec![[9, 8, 7], [1, 2, 3]]);
        for len in [4, 5] {
            std::fs::write(&p, crate::png_palette::tests::indexed_png(&vec![1; len])).unwrap();
            assert_eq!(
                load_rgb_png(&p).unwrap_err().msg,
                format!(
                    "expected an 8-bit RGB or RGBA PNG image: its PLTE chunk is {len} bytes, not a \
                     whole number of 3-byte palette entries"
                )
            );
        }
    }

    fn pose_err(text: &str) -> InputError {
        let dir = tempfile::tempdir().unwrap();
        let p = write(&dir, "pose.json", text);
        let e = load_pose_json(&p).unwrap_err();
        assert_eq!(e.file, p);
        e
    }

    #[test]
    fn pose_json_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        // Camera looking down from 1 m: qx = 1 maps optical (x, y, z) to base (x, −y, −z).
        let p = write(
            &dir,
            "pose.json",
            "{\"translation\": [0.5, 0, 1.0], \"rotation\": [1, 0, 0, 0]}",
        );
        let pose = load_pose_json(&p).unwrap();
        let q = guider_core::vision::transform(&pose, [0.1, 0.2, 0.8]);
        assert!(
            (q[0] - 0.6).abs() < 1e-12 && (q[1] + 0.2).abs() < 1e-12 && (q[2] - 0.2).abs() < 1e-12,
            "{q:?}"
        );
        let s = 0.5f64;
        let pose = pose_from_ros([1.0, -2.0, 0.25], [-s, s, -s, s]).unwrap();
        let p2 = dir.path().join("saved.json");
        save_pose_json(&p2, &pose).unwrap();
        let back = load_pose_json(&p2).unwrap();
        assert!((back.translation.vector - pose.translation.vector).norm() < 1e-15);
        assert!(back.rotation.angle_to(&pose.rotation) < 1e-12);
    }

    #[test]
    fn pose_json_errors_carry_the_line() {
        let e = pose_err("{\n  \"translation\": [0, 0],\n  \"rotation\": [0, 0, 0, 1]\n}");
        assert_eq!(e.line, Some(2));
        assert!(e.msg.contains("expected an array of length 3"), "{}", e.msg);
        assert!(!e.msg.contains(" at line "), "{}", e.msg);
        let e = pose_err("{\n  \"translation\": [0, 0, 0],\n  \"rotation\": [0, 0, 0, 2]\n}");
        assert_eq!(e.line, Some(3));
        assert!(e.msg.contains("unit quaternion"), "{}", e.msg);
        let e = pose_err("{\"translation\": [0, 0, 0]}");
        assert!(e.msg.contains("missing field `rotation`"), "{}", e.msg);
        let e = pose_err(
            "{\"translation\": [0, 0, 0], \"rotation\": [0, 0, 0, 1],\n \"frame\": \"base\"}",
        );
        assert_eq!(e.line, Some(2));
        assert!(e.msg.contains("unknown field `frame`"), "{}", e.msg);
        let e = pose_err("{\"translation\": [0, 0, \"x\"], \"rotation\": [0, 0, 0, 1]}");
        assert!(
            e.msg.starts_with("expected a pose {\"translation\""),
            "{}",
            e.msg
        );
        let e = pose_err("");
        assert!(e.msg.contains("EOF"), "{}", e.msg);
        let e = load_pose_json(Path::new("/nonexistent/p.json")).unwrap_err();
        assert!(e.msg.starts_with("cannot read pose JSON"), "{}", e.msg);
    }
}
