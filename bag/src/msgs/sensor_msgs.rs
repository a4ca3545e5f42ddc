//! `sensor_msgs`: camera images ([`Image`], [`CompressedImage`]), their calibration
//! ([`CameraInfo`] with [`RegionOfInterest`]) and point clouds ([`PointCloud2`], [`PointField`]).
//! Pixel access helpers are in [`crate::image_decode`] and [`crate::compressed_image`].

use serde::{Deserialize, Serialize};

use super::definitions::*;
use super::ros_message;
use super::std_msgs::Header;

/// `sensor_msgs/msg/Image`: an uncompressed image, `height` rows of `step` bytes.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Image {
    /// Acquisition time and optical frame.
    pub header: Header,
    /// Rows (px).
    pub height: u32,
    /// Columns (px).
    pub width: u32,
    /// Pixel encoding (`rgb8`, `bgr8`, `mono8`, `16UC1`, `32FC1`, ...).
    pub encoding: String,
    /// 0 little-endian, otherwise big-endian multi-byte pixels.
    pub is_bigendian: u8,
    /// Row length (bytes), at least `width * bytes per pixel`.
    pub step: u32,
    /// `step * height` bytes.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

/// `sensor_msgs/msg/CompressedImage`: a PNG or JPEG image.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    /// Acquisition time and optical frame.
    pub header: Header,
    /// `png`, `jpeg`, or image_transport's `"bgr8; jpeg compressed bgr8"` form.
    pub format: String,
    /// The compressed file bytes.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

/// `sensor_msgs/msg/RegionOfInterest`: a sub-window of the image (px); all zero = full image.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RegionOfInterest {
    /// Leftmost column (px).
    pub x_offset: u32,
    /// Top row (px).
    pub y_offset: u32,
    /// Rows (px).
    pub height: u32,
    /// Columns (px).
    pub width: u32,
    /// Whether a rectified sub-window is wanted.
    pub do_rectify: bool,
}

/// `sensor_msgs/msg/CameraInfo`: calibration of a pinhole camera.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    /// Acquisition time and optical frame.
    pub header: Header,
    /// Calibrated rows (px).
    pub height: u32,
    /// Calibrated columns (px).
    pub width: u32,
    /// `plumb_bob`, `rational_polynomial`, `equidistant`, ...
    pub distortion_model: String,
    /// Distortion coefficients (length depends on the model).
    pub d: Vec<f64>,
    /// Intrinsic matrix, 3×3 row-major: `[fx 0 cx; 0 fy cy; 0 0 1]` (px).
    pub k: [f64; 9],
    /// Rectification rotation, 3×3 row-major.
    pub r: [f64; 9],
    /// Projection matrix, 3×4 row-major (px).
    pub p: [f64; 12],
    /// Horizontal binning (0 or 1 = none).
    pub binning_x: u32,
    /// Vertical binning (0 or 1 = none).
    pub binning_y: u32,
    /// Region of interest.
    pub roi: RegionOfInterest,
}

/// `sensor_msgs/msg/PointField`: one field of a [`PointCloud2`] point.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointField {
    /// Field name (`x`, `y`, `z`, `rgb`, `intensity`, ...).
    pub name: String,
    /// Byte offset in the point.
    pub offset: u32,
    /// One of the `PointField::*` datatype constants.
    pub datatype: u8,
    /// Number of elements.
    pub count: u32,
}

impl PointField {
    /// `int8`.
    pub const INT8: u8 = 1;
    /// `uint8`.
    pub const UINT8: u8 = 2;
    /// `int16`.
    pub const INT16: u8 = 3;
    /// `uint16`.
    pub const UINT16: u8 = 4;
    /// `int32`.
    pub const INT32: u8 = 5;
    /// `uint32`.
    pub const UINT32: u8 = 6;
    /// `float32`.
    pub const FLOAT32: u8 = 7;
    /// `float64`.
    pub const FLOAT64: u8 = 8;
}

/// `sensor_msgs/msg/PointCloud2`: `height × width` points of `point_step` bytes each.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PointCloud2 {
    /// Time and frame of the points.
    pub header: Header,
    /// Rows (1 for an unordered cloud).
    pub height: u32,
    /// Points per row.
    pub width: u32,
    /// Layout of one point.
    pub fields: Vec<PointField>,
    /// Byte order of multi-byte fields.
    pub is_bigendian: bool,
    /// Bytes per point.
    pub point_step: u32,
    /// Bytes per row.
    pub row_step: u32,
    /// `row_step * height` bytes.
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
    /// True when no point is invalid (NaN/Inf).
    pub is_dense: bool,
}

ros_message!(Image, "sensor_msgs/msg/Image", def_sensor_msgs_image,
    "std_msgs/Header" => def_std_msgs_header,
    "builtin_interfaces/Time" => def_builtin_interfaces_time);
ros_message!(CompressedImage, "sensor_msgs/msg/CompressedImage", def_sensor_msgs_compressed_image,
    "std_msgs/Header" => def_std_msgs_header,
    "builtin_interfaces/Time" => def_builtin_interfaces_time);
ros_message!(
    RegionOfInterest,
    "sensor_msgs/msg/RegionOfInterest",
    def_sensor_msgs_region_of_interest
);
ros_message!(CameraInfo, "sensor_msgs/msg/CameraInfo", def_sensor_msgs_camera_info,
    "std_msgs/Header" => def_std_msgs_header,
    "builtin_interfaces/Time" => def_builtin_interfaces_time,
    "sensor_msgs/RegionOfInterest" => def_sensor_msgs_region_of_interest);
ros_message!(
    PointField,
    "sensor_msgs/msg/PointField",
    def_sensor_msgs_point_field
);
ros_message!(PointCloud2, "sensor_msgs/msg/PointCloud2", def_sensor_msgs_point_cloud2,
    "std_msgs/Header" => def_std_msgs_header,
    "builtin_interfaces/Time" => def_builtin_interfaces_time,
    "sensor_msgs/PointField" => def_sensor_msgs_point_field);
