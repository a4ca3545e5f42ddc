//! `nav_msgs`: [`OccupancyGrid`] (the map, with [`MapMetaData`]) and [`Odometry`] (the base).

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Time;
use super::definitions::*;
use super::geometry_msgs::{Pose, PoseWithCovariance, TwistWithCovariance};
use super::ros_message;
use super::std_msgs::Header;

/// `nav_msgs/msg/MapMetaData`: geometry of an occupancy grid.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MapMetaData {
    /// When the map was loaded.
    pub map_load_time: Time,
    /// Cell edge length (m/cell).
    pub resolution: f32,
    /// Cells per row.
    pub width: u32,
    /// Rows.
    pub height: u32,
    /// Pose of cell (0, 0)'s corner in the map frame (m).
    pub origin: Pose,
}

/// `nav_msgs/msg/OccupancyGrid`: row-major cells, row 0 at the origin; -1 unknown, 0..=100
/// occupancy probability (%).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct OccupancyGrid {
    /// Time and map frame.
    pub header: Header,
    /// Grid geometry.
    pub info: MapMetaData,
    /// `width * height` cells.
    pub data: Vec<i8>,
}

/// `nav_msgs/msg/Odometry`: pose in `header.frame_id`, twist in `child_frame_id` (the body frame).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Time and the pose's frame (`odom` or `map`).
    pub header: Header,
    /// The frame the twist is expressed in (`base_link`).
    pub child_frame_id: String,
    /// Pose of `child_frame_id` in `header.frame_id`.
    pub pose: PoseWithCovariance,
    /// Velocity in `child_frame_id`.
    pub twist: TwistWithCovariance,
}

ros_message!(MapMetaData, "nav_msgs/msg/MapMetaData", def_nav_msgs_map_meta_data,
    "builtin_interfaces/Time" => def_builtin_interfaces_time,
    "geometry_msgs/Pose" => def_geometry_msgs_pose,
    "geometry_msgs/Point" => def_geometry_msgs_point,
    "geometry_msgs/Quaternion" => def_geometry_msgs_quaternion);
ros_message!(OccupancyGrid, "nav_msgs/msg/OccupancyGrid", def_nav_msgs_occupancy_grid,
    "std_msgs/Header" => def_std_msgs_header,
    "builtin_interfaces/Time" => def_builtin_interfaces_time,
    "nav_msgs/MapMetaData" => def_nav_msgs_map_meta_data,
    "geometry_msgs/Pose" => def_geometry_msgs_pose,
    "geometry_msgs/Point" => def_geometry_msgs_point,
    "geometry_msgs/Quaternion" => def_geometry_msgs_quaternion);
ros_message!(Odometry, "nav_msgs/msg/Odometry", def_nav_msgs_odometry,
    "std_msgs/Header" => def_std_msgs_header,
    "builtin_interfaces/Time" => def_builtin_interfaces_time,
    "geometry_msgs/PoseWithCovariance" => def_geometry_msgs_pose_with_covariance,
    "geometry_msgs/Pose" => def_geometry_msgs_pose,
    "geometry_msgs/Point" => def_geometry_msgs_point,
    "geometry_msgs/Quaternion" => def_geometry_msgs_quaternion,
    "geometry_msgs/TwistWithCovariance" => def_geometry_msgs_twist_with_covariance,
    "geometry_msgs/Twist" => def_geometry_msgs_twist,
    "geometry_msgs/Vector3" => def_geometry_msgs_vector3);
