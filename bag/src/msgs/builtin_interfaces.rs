//! `builtin_interfaces`: [`Time`] and [`Duration`] (seconds and nanoseconds; see
//! [`crate::time_nanos`] for conversions to and from integer nanoseconds).

use serde::{Deserialize, Serialize};

use super::definitions::*;
use super::ros_message;

/// `builtin_interfaces/msg/Time`: a point in time, `sec` s + `nanosec` ns since the epoch
/// (`nanosec` in `0..1_000_000_000` when normalised).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Time {
    /// Whole seconds (s).
    pub sec: i32,
    /// Nanoseconds past `sec` (ns).
    pub nanosec: u32,
}

/// `builtin_interfaces/msg/Duration`: a signed span, `sec` s + `nanosec` ns (`nanosec` in
/// `0..1_000_000_000` when normalised, also for negative spans: -1.5 s is `sec -2, nanosec 5e8`).
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize,
)]
pub struct Duration {
    /// Whole seconds (s), may be negative.
    pub sec: i32,
    /// Nanoseconds added to `sec` (ns).
    pub nanosec: u32,
}

ros_message!(
    Time,
    "builtin_interfaces/msg/Time",
    def_builtin_interfaces_time
);
ros_message!(
    Duration,
    "builtin_interfaces/msg/Duration",
    def_builtin_interfaces_duration
);
