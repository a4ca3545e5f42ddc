//! `std_msgs`: [`Header`] and [`String`] (guider's labels, cues and events are `String`s holding
//! JSON).

use serde::{Deserialize, Serialize};

use super::builtin_interfaces::Time;
use super::definitions::*;
use super::ros_message;

/// `std_msgs/msg/Header`: acquisition time and coordinate frame of a stamped message.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Header {
    /// Acquisition time.
    pub stamp: Time,
    /// Coordinate frame the data is expressed in.
    pub frame_id: std::string::String,
}

/// `std_msgs/msg/String`: one string.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct String {
    /// The text (UTF-8).
    pub data: std::string::String,
}

ros_message!(Header, "std_msgs/msg/Header", def_std_msgs_header,
    "builtin_interfaces/Time" => def_builtin_interfaces_time);
ros_message!(String, "std_msgs/msg/String", def_std_msgs_string);
