//! `tf2_msgs`: [`TFMessage`], the `/tf` and `/tf_static` payload.

use serde::{Deserialize, Serialize};

use super::definitions::*;
use super::geometry_msgs::TransformStamped;
use super::ros_message;

/// `tf2_msgs/msg/TFMessage`: a batch of transforms.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TFMessage {
    /// The transforms, each parent → child at its stamp.
    pub transforms: Vec<TransformStamped>,
}

ros_message!(TFMessage, "tf2_msgs/msg/TFMessage", def_tf2_msgs_tf_message,
    "geometry_msgs/TransformStamped" => def_geometry_msgs_transform_stamped,
    "std_msgs/Header" => def_std_msgs_header,
    "builtin_interfaces/Time" => def_builtin_interfaces_time,
    "geometry_msgs/Transform" => def_geometry_msgs_transform,
    "geometry_msgs/Vector3" => def_geometry_msgs_vector3,
    "geometry_msgs/Quaternion" => def_geometry_msgs_quaternion);
