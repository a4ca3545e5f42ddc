//! Reading a trial recording, simulated or real (one rosbag2 MCAP file or a rosbag2 folder), into
//! guider's observations: the map, the base odometry and the TCP in the map frame, the RGB-D
//! snapshot that starts the manipulation phase, and the labels, cues and events.
//!
//! Which topic holds what comes from the config's `[input]` table (see [`InputSettings`]), so a
//! user's own recording replays without code changes. What real bags hold is handled:
//! - the Odometry twist is expressed in its `child_frame_id` (REP 105): it is rotated into the map
//!   frame through the odometry's own orientation and the TF from the map to its `frame_id`;
//! - TF trees with `map → odom → base_link` chains, `/tf_static`, several parents along a chain;
//!   a lookup interpolates each edge linearly (slerp for the rotation) and holds the first or last
//!   sample outside its time range (TF would refuse; a replay prefers the nearest transform);
//! - depth as `16UC1` (mm) or `32FC1` (m), or a `compressedDepth` `CompressedImage`
//!   ([`crate::compressed_depth`]); colour as `sensor_msgs/Image` or `CompressedImage`;
//! - depth in the depth camera's own frame (a RealSense `image_rect_raw`), registered into the
//!   colour camera with the depth camera_info and the extrinsic from TF
//!   ([`crate::depth_registration`], `[input] register_depth`);
//! - the TCP from a `PoseStamped` topic (in any frame TF knows) or from a TF frame (`tcp_frame`);
//! - the manipulation phase starting at the `scan_end` event, or without one at the first
//!   `scan_cloud` message, or at a configured time.
//!
//! Every problem is an error naming the file and the topic (and the type found), never a panic.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::msgs::geometry_msgs::{PoseStamped, Quaternion, TransformStamped};
use crate::msgs::nav_msgs::{OccupancyGrid as RosGrid, Odometry};
use crate::msgs::sensor_msgs::{CameraInfo, CompressedImage, Image, PointCloud2};
use crate::msgs::std_msgs::String as RosString;
use crate::msgs::tf2_msgs::TFMessage;
use crate::msgs::RosMessage;
use crate::BagReader;
use guider_core::grid::{GridGeometry, OccupancyGrid};
use guider_core::perception::Snapshot;
use guider_core::vision::{DepthImage, Intrinsics, Pose, RgbImage};
use guider_core::{OdomSample, TcpSample};
use nalgebra::{Quaternion as NQuat, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;

/// The topic of each stream (`[input.topics]`); the defaults are the simulator's own names.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Topics {
    /// `nav_msgs/OccupancyGrid`: the map (the first message is used).
    pub map: String,
    /// `nav_msgs/Odometry`: the base.
    pub odom: String,
    /// `tf2_msgs/TFMessage`: the dynamic transforms.
    pub tf: String,
    /// `tf2_msgs/TFMessage`: the static transforms (optional topic).
    pub tf_static: String,
    /// `geometry_msgs/PoseStamped`: the TCP (unused when `tcp_frame` is set).
    pub tcp: String,
    /// `sensor_msgs/Image` or `sensor_msgs/CompressedImage`: the colour camera.
    pub color: String,
    /// `sensor_msgs/CameraInfo` of the colour camera.
    pub color_info: String,
    /// `sensor_msgs/Image` (16UC1 mm or 32FC1 m) or `sensor_msgs/CompressedImage` with a
    /// `compressedDepth` format (png or rvl): depth aligned to the colour camera, or the depth
    /// camera's own image (registered into the colour camera, see `register_depth`).
    pub depth: String,
    /// `sensor_msgs/CameraInfo` of the depth image (its intrinsics and optical frame).
    pub depth_info: String,
    /// `sensor_msgs/PointCloud2`: the fused scan (the operator's view).
    pub scan_cloud: String,
    /// `std_msgs/String` with JSON: the ground truth (optional topic).
    pub labels: String,
    /// `std_msgs/String` with JSON: the cues given to the operator (optional topic).
    pub cues: String,
    /// `std_msgs/String` with JSON: the events (`nav_contact`, `scan_start`, `scan_end`,
    /// `grasp_command`; optional topic).
    pub events: String,
}

impl Default for Topics {
    fn default() -> Self {
        Self {
            map: "/map".into(),
            odom: "/odom".into(),
            tf: "/tf".into(),
            tf_static: "/tf_static".into(),
            tcp: "/tcp_pose".into(),
            color: "/camera/color/image_raw".into(),
            color_info: "/camera/color/camera_info".into(),
            depth: "/camera/aligned_depth_to_color/image_raw".into(),
            depth_info: "/camera/aligned_depth_to_color/camera_info".into(),
            scan_cloud: "/scan/points".into(),
            labels: "/guider/labels".into(),
            cues: "/guider/cues".into(),
            events: "/guider/events".into(),
        }
    }
}

/// When the manipulation phase starts (`[input] manip_start`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum ManipStart {
    /// `"auto"` (the `scan_end` event, else the first scan cloud), `"scan_end"` or
    /// `"scan_cloud"`.
    Rule(String),
    /// Seconds after the recording's first message.
    At(f64),
}

/// When the depth image is registered into the colour camera (`[input] register_depth`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RegisterDepth {
    /// When the depth camera_info's `frame_id` differs from the colour camera_info's (the
    /// default): a bag with `aligned_depth_to_color` is read as is.
    Auto,
    /// Never: the depth image must be aligned to colour (same size).
    Never,
    /// Always (needs the depth camera_info and, for different frames, the extrinsic in TF).
    Always,
}

/// The `[input]` table of a pipeline config.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InputSettings {
    /// Topic names.
    pub topics: Topics,
    /// The fixed frame everything is expressed in; default `"map"`.
    pub map_frame: String,
    /// The robot base frame, the odometry's `child_frame_id`; default `"base_link"`. guider
    /// reads the base pose from the odometry itself, so a recording whose odometry names another
    /// child frame is read all the same, with a warning.
    pub base_frame: String,
    /// A TF frame to read the TCP from (e.g. `"tool0"`); empty (default) reads the `tcp` topic.
    pub tcp_frame: String,
    /// When the manipulation phase starts; default `"auto"`.
    pub manip_start: ManipStart,
    /// When the depth image is registered into the colour camera; default `"auto"`.
    pub register_depth: RegisterDepth,
}

impl Default for InputSettings {
    fn default() -> Self {
        Self {
            topics: Topics::default(),
            map_frame: "map".into(),
            base_frame: "base_link".into(),
            tcp_frame: String::new(),
            manip_start: ManipStart::Rule("auto".into()),
            register_depth: RegisterDepth::Auto,
        }
    }
}

impl InputSettings {
    /// Parses the `[input]` section of a plan; errors carry the config file and line.
    pub fn from_plan(plan: &guider_core::Plan) -> Result<Self, guider_core::ConfigError> {
        let s: Self =
            guider_core::params::parse(&plan.input.table).map_err(|e| plan.input.param_error(e))?;
        match &s.manip_start {
            ManipStart::Rule(r) if !["auto", "scan_end", "scan_cloud"].contains(&r.as_str()) => {
                return Err(plan.input.error(
                    "manip_start",
                    format!("{r:?}: expected \"auto\", \"scan_end\", \"scan_cloud\" or a time in seconds"),
                ))
            }
            ManipStart::At(t) if !(t.is_finite() && *t >= 0.0) => {
                return Err(plan.input.error(
                    "manip_start",
                    format!("{t}: expected a time ≥ 0 s after the recording's start"),
                ))
            }
            _ => {}
        }
        for (k, v) in [("map_frame", &s.map_frame), ("base_frame", &s.base_frame)] {
            if v.is_empty() {
                return Err(plan.input.error(k, "expected a frame name"));
            }
        }
        Ok(s)
    }
}

/// A recording read into guider's observations, every pose and velocity in the map frame.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The file or folder read.
    pub source: PathBuf,
    /// Time of the recording's first message (ns).
    pub start_ns: i64,
    /// Time of its last message (ns).
    pub end_ns: i64,
    /// The map (the first message on the map topic).
    pub map: Option<OccupancyGrid>,
    /// Base odometry: position, velocity and yaw in the map frame.
    pub odom: Vec<OdomSample>,
    /// The TCP in the map frame.
    pub tcp: Vec<TcpSample>,
    /// When the manipulation phase starts (ns), if the recording has one.
    pub manip_start_ns: Option<i64>,
    /// The RGB-D snapshot of the manipulation phase: the last colour frame at or before its
    /// start (the snapshot stored during the scan; else the first after it), the depth frame
    /// nearest to it in time, the camera pose in the map frame.
    pub snapshot: Option<Snapshot>,
    /// Ground-truth labels (time, JSON).
    pub labels: Vec<(i64, serde_json::Value)>,
    /// Cues (time, JSON).
    pub cues: Vec<(i64, serde_json::Value)>,
    /// Events (time, JSON with at least `"event"`).
    pub events: Vec<(i64, serde_json::Value)>,
    /// Things worth a line on stderr (a missing optional topic, an assumption made).
    pub warnings: Vec<String>,
}

impl Recording {
    /// The time of the first event named `name`.
    pub fn event(&self, name: &str) -> Option<i64> {
        first_event(&self.events, name)
    }

    /// The labels' `{"kind": "scene"}` message (the trial, its regions and objects), if any.
    pub fn scene(&self) -> Option<&serde_json::Value> {
        self.labels
            .iter()
            .find(|(_, v)| v.get("kind").and_then(|k| k.as_str()) == Some("scene"))
            .map(|(_, v)| v)
    }
}

/// The time of the first event named `name` in `events`.
fn first_event(events: &[(i64, serde_json::Value)], name: &str) -> Option<i64> {
    events
        .iter()
        .find(|(_, v)| v.get("event").and_then(|e| e.as_str()) == Some(name))
        .map(|&(t, _)| t)
}

/// A recording that cannot be read as asked, with the file (and topic) it concerns.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {msg}")]
pub struct RecordingError {
    /// The file or folder.
    pub file: PathBuf,
    /// What is wrong.
    pub msg: String,
}

fn rerr(file: &Path, msg: impl Into<String>) -> RecordingError {
    RecordingError {
        file: file.to_path_buf(),
        msg: msg.into(),
    }
}

/// `builtin_interfaces/Time` → ns.
fn stamp_ns(t: &crate::msgs::builtin_interfaces::Time) -> i64 {
    t.sec as i64 * 1_000_000_000 + t.nanosec as i64
}

fn unit_quat(q: &Quaternion) -> Option<UnitQuaternion<f64>> {
    let n = NQuat::new(q.w, q.x, q.y, q.z);
    let norm = n.norm();
    (norm.is_finite() && norm > 1e-9).then(|| UnitQuaternion::from_quaternion(n))
}

fn iso(t: [f64; 3], q: &Quaternion) -> Option<Pose> {
    t.iter()
        .all(|v| v.is_finite())
        .then_some(())
        .and_then(|_| unit_quat(q))
        .map(|r| Pose::from_parts(Translation3::new(t[0], t[1], t[2]), r))
}

/// One TF edge parent → child over time.
#[derive(Debug, Clone)]
struct Edge {
    parent: String,
    /// (time ns, parent ← child transform), time-sorted; one sample for a static edge.
    samples: Vec<(i64, Pose)>,
}

/// The TF tree of a recording: for each child frame its parent and its transforms over time.
#[derive(Debug, Clone, Default)]
pub struct TfTree {
    edges: BTreeMap<String, Edge>,
}

impl TfTree {
    fn add(&mut self, tf: &TransformStamped, is_static: bool) -> Result<(), String> {
        let tr = &tf.transform.translation;
        let pose = iso([tr.x, tr.y, tr.z], &tf.transform.rotation).ok_or_else(|| {
            format!(
                "transform {} → {} holds a non-finite translation or a zero quaternion",
                tf.header.frame_id, tf.child_frame_id
            )
        })?;
        let t = if is_static {
            i64::MIN
        } else {
            stamp_ns(&tf.header.stamp)
        };
        let e = self
            .edges
            .entry(tf.child_frame_id.clone())
            .or_insert_with(|| Edge {
                parent: tf.header.frame_id.clone(),
                samples: Vec::new(),
            });
        if e.parent != tf.header.frame_id {
            return Err(format!(
                "frame {} has two parents, {} and {}",
                tf.child_frame_id, e.parent, tf.header.frame_id
            ));
        }
        e.samples.push((t, pose));
        Ok(())
    }

    fn sort(&mut self) {
        for e in self.edges.values_mut() {
            // Stable: equal stamps keep recording order; the later duplicate wins in `at`.
            e.samples.sort_by_key(|s| s.0);
        }
    }

    /// The parent ← child transform of an edge at time t.
    fn at(e: &Edge, t: i64) -> Pose {
        let s = &e.samples;
        let i = s.partition_point(|x| x.0 <= t);
        if i == 0 {
            return s[0].1;
        }
        if i == s.len() {
            return s[i - 1].1;
        }
        let (t0, a) = s[i - 1];
        let (t1, b) = s[i];
        if t1 == t0 {
            return b;
        }
        let w = (t - t0) as f64 / (t1 - t0) as f64;
        let tr = a.translation.vector.lerp(&b.translation.vector, w);
        let rot = a
            .rotation
            .try_slerp(&b.rotation, w, 1e-12)
            .unwrap_or(b.rotation);
        Pose::from_parts(Translation3::from(tr), rot)
    }

    /// The frames from `frame` up to its root, with root ← frame transforms at time t.
    fn to_root(&self, frame: &str, t: i64) -> Vec<(String, Pose)> {
        let mut out = vec![(frame.to_string(), Pose::identity())];
        let mut cur = frame.to_string();
        let mut acc = Pose::identity();
        while let Some(e) = self.edges.get(&cur) {
            acc = Self::at(e, t) * acc;
            cur = e.parent.clone();
            if out.iter().any(|(f, _)| *f == cur) {
                break; // a cycle: stop rather than loop
            }
            out.push((cur.clone(), acc));
        }
        out
    }

    /// `target ← source` at time t: a point in `source` coordinates, expressed in `target`.
    pub fn lookup(&self, target: &str, source: &str, t: i64) -> Option<Pose> {
        if target == source {
            return Some(Pose::identity());
        }
        let up_s = self.to_root(source, t);
        let up_t = self.to_root(target, t);
        for (f, anc_from_s) in &up_s {
            if let Some((_, anc_from_t)) = up_t.iter().find(|(g, _)| g == f) {
                return Some(anc_from_t.inverse() * anc_from_s);
            }
        }
        None
    }

    /// Stamps of the edge whose child is `frame`.
    fn stamps_of(&self, frame: &str) -> Vec<i64> {
        self.edges
            .get(frame)
            .map(|e| {
                e.samples
                    .iter()
                    .map(|s| s.0)
                    .filter(|&t| t != i64::MIN)
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// A topic's messages of type T, or an error naming the topic and the type found.
fn read<T: RosMessage>(
    bag: &BagReader,
    file: &Path,
    topic: &str,
    optional: bool,
) -> Result<Vec<(u64, T)>, RecordingError> {
    if !bag.topics().iter().any(|t| t.topic == topic) {
        if optional {
            return Ok(Vec::new());
        }
        let present: Vec<&str> = bag.topics().iter().map(|t| t.topic.as_str()).collect();
        return Err(rerr(
            file,
            format!(
                "topic {topic} ({}) is missing (set its name under [input.topics]); topics present: {}",
                T::TYPE,
                present.join(", ")
            ),
        ));
    }
    bag.read_topic::<T>(topic)
        .map_err(|e| rerr(file, e.to_string()))
}

fn type_of<'a>(bag: &'a BagReader, topic: &str) -> Option<&'a str> {
    bag.topic(topic).ok().map(|t| t.type_name.as_str())
}

fn json_topic(
    bag: &BagReader,
    file: &Path,
    topic: &str,
) -> Result<Vec<(i64, serde_json::Value)>, RecordingError> {
    read::<RosString>(bag, file, topic, true)?
        .into_iter()
        .map(|(t, m)| {
            serde_json::from_str(&m.data)
                .map(|v| (t as i64, v))
                .map_err(|e| {
                    rerr(
                        file,
                        format!(
                            "topic {topic}: message at {t} ns is not JSON ({e}): {:?}",
                            m.data
                        ),
                    )
                })
        })
        .collect()
}

/// `nav_msgs/OccupancyGrid` → the ternary grid, with map_server's default thresholds
/// (occupied ≥ 65, free ≤ 19, else unknown; −1 unknown).
fn grid_from_ros(m: &RosGrid, file: &Path, topic: &str) -> Result<OccupancyGrid, RecordingError> {
    let info = &m.info;
    let n = info.width as usize * info.height as usize;
    if m.data.len() != n || n == 0 {
        return Err(rerr(
            file,
            format!(
                "topic {topic}: {} cells for a {}×{} map",
                m.data.len(),
                info.width,
                info.height
            ),
        ));
    }
    if !(info.resolution > 0.0 && info.resolution.is_finite()) {
        return Err(rerr(
            file,
            format!(
                "topic {topic}: resolution {} m; expected > 0",
                info.resolution
            ),
        ));
    }
    let o = &info.origin;
    let yaw = unit_quat(&o.orientation).map(|q| q.euler_angles().2);
    if !matches!(yaw, Some(y) if y.abs() < 1e-6) {
        return Err(rerr(
            file,
            format!("topic {topic}: the map origin is rotated (yaw {yaw:?} rad); expected an axis-aligned map"),
        ));
    }
    let occ = m
        .data
        .iter()
        .map(|&v| match v {
            v if v < 0 => -1,
            v if v >= 65 => 1,
            v if v <= 19 => 0,
            _ => -1,
        })
        .collect();
    Ok(OccupancyGrid {
        geometry: GridGeometry {
            width: info.width as usize,
            height: info.height as usize,
            // float32 on the wire: its shortest decimal (0.05, not 0.05000000074505806).
            resolution: info
                .resolution
                .to_string()
                .parse()
                .unwrap_or(info.resolution as f64),
            origin: [o.position.x, o.position.y],
        },
        occ,
    })
}

fn intrinsics(ci: &CameraInfo) -> Intrinsics {
    Intrinsics {
        width: ci.width,
        height: ci.height,
        fx: ci.k[0],
        fy: ci.k[4],
        cx: ci.k[2],
        cy: ci.k[5],
    }
}

/// Reads a recording with the given settings.
pub fn read_recording(path: &Path, s: &InputSettings) -> Result<Recording, RecordingError> {
    let bag = BagReader::open(path).map_err(|e| rerr(path, e.to_string()))?;
    let tp = &s.topics;
    let mut warnings: Vec<String> = bag.warnings().to_vec();
    let (start_ns, end_ns) = bag.topics().iter().fold((i64::MAX, i64::MIN), |(a, b), t| {
        (a.min(t.first_ns as i64), b.max(t.last_ns as i64))
    });
    if start_ns > end_ns {
        return Err(rerr(path, "the recording holds no message"));
    }

    // TF.
    let mut tf = TfTree::default();
    for (topic, is_static) in [(&tp.tf_static, true), (&tp.tf, false)] {
        for (_, m) in read::<TFMessage>(&bag, path, topic, true)? {
            for t in &m.transforms {
                tf.add(t, is_static)
                    .map_err(|e| rerr(path, format!("topic {topic}: {e}")))?;
            }
        }
    }
    tf.sort();

    // Map.
    let map = match read::<RosGrid>(&bag, path, &tp.map, false)?.first() {
        Some((_, m)) => {
            if m.header.frame_id != s.map_frame && !m.header.frame_id.is_empty() {
                warnings.push(format!(
                    "topic {}: map in frame {:?}, taken as the map frame {:?}",
                    tp.map, m.header.frame_id, s.map_frame
                ));
            }
            Some(grid_from_ros(m, path, &tp.map)?)
        }
        None => None,
    };

    // Odometry, rotated into the map frame.
    let mut odom = Vec::new();
    let mut warned_frame = false;
    let mut warned_child = false;
    for (_, m) in read::<Odometry>(&bag, path, &tp.odom, false)? {
        let t = stamp_ns(&m.header.stamp);
        // The odometry's child frame is the base (REP 105); a different name means the config
        // and the recording disagree about which frame is the robot. The pose is read either
        // way (guider needs no base-frame TF), so this is a warning, not an error.
        if !warned_child && !m.child_frame_id.is_empty() && m.child_frame_id != s.base_frame {
            warnings.push(format!(
                "topic {}: child_frame_id {:?}, but [input] base_frame is {:?}; the odometry is read as the base's pose (set base_frame to silence this)",
                tp.odom, m.child_frame_id, s.base_frame
            ));
            warned_child = true;
        }
        let p = &m.pose.pose;
        let Some(pose_in_frame) = iso([p.position.x, p.position.y, p.position.z], &p.orientation)
        else {
            return Err(rerr(
                path,
                format!(
                    "topic {}: odometry at {t} ns has a non-finite pose",
                    tp.odom
                ),
            ));
        };
        let frame = if m.header.frame_id.is_empty() {
            s.map_frame.as_str()
        } else {
            m.header.frame_id.as_str()
        };
        let map_from_frame = match tf.lookup(&s.map_frame, frame, t) {
            Some(x) => x,
            None => {
                if !warned_frame {
                    warnings.push(format!(
                        "topic {}: no transform {} → {frame}; odometry taken as map-frame",
                        tp.odom, s.map_frame
                    ));
                    warned_frame = true;
                }
                Pose::identity()
            }
        };
        let base = map_from_frame * pose_in_frame;
        let l = &m.twist.twist.linear;
        let v_map = base.rotation * Vector3::new(l.x, l.y, l.z);
        if !v_map.iter().all(|v| v.is_finite()) {
            return Err(rerr(
                path,
                format!(
                    "topic {}: odometry at {t} ns has a non-finite twist",
                    tp.odom
                ),
            ));
        }
        let tr = base.translation.vector;
        odom.push(OdomSample {
            t_ns: t,
            x: tr.x,
            y: tr.y,
            vx: v_map.x,
            vy: v_map.y,
            yaw: Some(base.rotation.euler_angles().2),
        });
    }
    // Time order (stable for equal stamps). Header stamps that run backwards in log order are a
    // clock or driver fault the user should hear of; sorting by stamp is still the right reading.
    let backwards = odom.windows(2).filter(|w| w[1].t_ns < w[0].t_ns).count();
    if backwards > 0 {
        warnings.push(format!(
            "topic {}: {backwards} header stamp(s) earlier than the message before (in log order); the samples are taken in stamp order",
            tp.odom
        ));
    }
    odom.sort_by_key(|o| o.t_ns);

    // Labels, cues, events.
    let labels = json_topic(&bag, path, &tp.labels)?;
    let cues = json_topic(&bag, path, &tp.cues)?;
    let events = json_topic(&bag, path, &tp.events)?;
    let event_at = |name: &str| first_event(&events, name);
    let first_cloud = bag
        .topics()
        .iter()
        .find(|t| t.topic == tp.scan_cloud)
        .map(|t| t.first_ns as i64);
    if let Some(ty) = type_of(&bag, &tp.scan_cloud) {
        if ty != PointCloud2::TYPE {
            return Err(rerr(
                path,
                format!(
                    "topic {}: type {ty}; expected {}",
                    tp.scan_cloud,
                    PointCloud2::TYPE
                ),
            ));
        }
    }
    let manip_start_ns = match &s.manip_start {
        ManipStart::At(sec) => Some(start_ns + (sec * 1e9).round() as i64),
        ManipStart::Rule(r) => match r.as_str() {
            "scan_end" => Some(event_at("scan_end").ok_or_else(|| {
                rerr(
                    path,
                    format!(
                        "manip_start = \"scan_end\", but {} has no scan_end event",
                        tp.events
                    ),
                )
            })?),
            "scan_cloud" => Some(first_cloud.ok_or_else(|| {
                rerr(
                    path,
                    format!(
                        "manip_start = \"scan_cloud\", but topic {} is missing",
                        tp.scan_cloud
                    ),
                )
            })?),
            _ => event_at("scan_end").or(first_cloud),
        },
    };

    if let (ManipStart::At(sec), Some(t)) = (&s.manip_start, manip_start_ns) {
        if t > end_ns {
            return Err(rerr(
                path,
                format!(
                    "key `input.manip_start` = {sec} s is after the recording's end ({} s after its start); expected a time within it",
                    (end_ns - start_ns) as f64 * 1e-9
                ),
            ));
        }
    }

    // TCP, in the map frame.
    let mut tcp = Vec::new();
    if s.tcp_frame.is_empty() {
        // Required when there is a manipulation phase: the end-effector layer runs on it.
        for (_, m) in read::<PoseStamped>(&bag, path, &tp.tcp, manip_start_ns.is_none())? {
            let t = stamp_ns(&m.header.stamp);
            let p = &m.pose;
            let Some(pose) = iso([p.position.x, p.position.y, p.position.z], &p.orientation) else {
                return Err(rerr(
                    path,
                    format!("topic {}: TCP pose at {t} ns is not finite", tp.tcp),
                ));
            };
            let frame = if m.header.frame_id.is_empty() {
                s.map_frame.as_str()
            } else {
                m.header.frame_id.as_str()
            };
            let Some(map_from_frame) = tf.lookup(&s.map_frame, frame, t) else {
                return Err(rerr(
                    path,
                    format!(
                        "topic {}: TCP in frame {frame:?}, but TF has no chain from {:?} to it",
                        tp.tcp, s.map_frame
                    ),
                ));
            };
            let q = (map_from_frame * pose).translation.vector;
            tcp.push(TcpSample {
                t_ns: t,
                p: [q.x, q.y, q.z],
            });
        }
    } else {
        let stamps = tf.stamps_of(&s.tcp_frame);
        if stamps.is_empty() {
            return Err(rerr(
                path,
                format!("tcp_frame {:?}: no such frame on {}", s.tcp_frame, tp.tf),
            ));
        }
        for t in stamps {
            let Some(x) = tf.lookup(&s.map_frame, &s.tcp_frame, t) else {
                return Err(rerr(
                    path,
                    format!(
                        "tcp_frame {:?}: TF has no chain from {:?} to it",
                        s.tcp_frame, s.map_frame
                    ),
                ));
            };
            let q = x.translation.vector;
            tcp.push(TcpSample {
                t_ns: t,
                p: [q.x, q.y, q.z],
            });
        }
    }
    tcp.sort_by_key(|x| x.t_ns);
    tcp.dedup_by_key(|x| x.t_ns);

    // The snapshot.
    let snapshot = match manip_start_ns {
        None => {
            warnings.push(format!(
                "no manipulation phase: no scan_end event on {} and no {} message",
                tp.events, tp.scan_cloud
            ));
            None
        }
        Some(t0) => read_snapshot(&bag, path, s, &tf, t0, &mut warnings)?,
    };

    let rec = Recording {
        source: path.to_path_buf(),
        start_ns,
        end_ns,
        map,
        odom,
        tcp,
        manip_start_ns,
        snapshot,
        labels,
        cues,
        events,
        warnings,
    };
    check_recording(&rec, tp).map_err(|m| rerr(path, m))?;
    Ok(rec)
}

/// What no real run gives and guider refuses in a recording (issue 17, item 3; the table in
/// docs/reliability.md): a stream gap over [`MAX_GAP_S`], a position beyond [`MAX_MAGNITUDE`],
/// two odometry samples at one stamp with different poses, the trial events out of order, and
/// ground truth naming a region or object the scene does not have.
fn check_recording(rec: &Recording, tp: &Topics) -> Result<(), String> {
    use crate::formats::text::{MAX_GAP_S, MAX_MAGNITUDE};
    let secs = |t: i64| (t - rec.start_ns) as f64 * 1e-9;
    let gap = |topic: &str, t: &[i64]| -> Result<(), String> {
        match t.windows(2).find(|w| (w[1] - w[0]) as f64 * 1e-9 > MAX_GAP_S) {
            Some(w) => Err(format!(
                "topic {topic}: a gap of {} s after t = {} s; expected gaps under {MAX_GAP_S} s within one stream (split the recording at the gap)",
                (w[1] - w[0]) as f64 * 1e-9,
                secs(w[0])
            )),
            None => Ok(()),
        }
    };
    let odom_t: Vec<i64> = rec.odom.iter().map(|o| o.t_ns).collect();
    let tcp_t: Vec<i64> = rec.tcp.iter().map(|o| o.t_ns).collect();
    gap(&tp.odom, &odom_t)?;
    gap(&tp.tcp, &tcp_t)?;
    let big = |v: &[f64]| v.iter().any(|x| x.abs() > MAX_MAGNITUDE);
    if let Some(o) = rec.odom.iter().find(|o| big(&[o.x, o.y, o.vx, o.vy])) {
        return Err(format!(
            "topic {}: odometry at t = {} s is ({}, {}) m, ({}, {}) m/s; expected magnitudes of at most {MAX_MAGNITUDE:e} (a unit or frame error?)",
            tp.odom, secs(o.t_ns), o.x, o.y, o.vx, o.vy
        ));
    }
    if let Some(o) = rec.tcp.iter().find(|o| big(&o.p)) {
        return Err(format!(
            "topic {}: TCP at t = {} s is {:?} m; expected magnitudes of at most {MAX_MAGNITUDE:e}",
            tp.tcp,
            secs(o.t_ns),
            o.p
        ));
    }
    if let Some(w) = rec
        .odom
        .windows(2)
        .find(|w| w[0].t_ns == w[1].t_ns && (w[0].x, w[0].y) != (w[1].x, w[1].y))
    {
        return Err(format!(
            "topic {}: two odometry messages stamped t = {} s at different positions ({}, {}) and ({}, {}); expected one pose per stamp",
            tp.odom, secs(w[0].t_ns), w[0].x, w[0].y, w[1].x, w[1].y
        ));
    }
    // The trial's events in the order a run makes them.
    const ORDER: [&str; 4] = ["nav_contact", "scan_start", "scan_end", "grasp_command"];
    let at: Vec<(&str, i64)> = ORDER
        .iter()
        .filter_map(|&e| rec.event(e).map(|t| (e, t)))
        .collect();
    if let Some(w) = at.windows(2).find(|w| w[1].1 < w[0].1) {
        return Err(format!(
            "topic {}: event {} at t = {} s comes before {} at t = {} s; expected {}",
            tp.events,
            w[1].0,
            secs(w[1].1),
            w[0].0,
            secs(w[0].1),
            ORDER.join(" ≤ ")
        ));
    }
    // Ground truth names only what the scene has.
    if let Some(scene) = rec.scene() {
        let names = |key: &str| -> Vec<&str> {
            scene[key]
                .as_array()
                .map(|a| a.iter().filter_map(|x| x["name"].as_str()).collect())
                .unwrap_or_default()
        };
        let (regions, objects) = (names("regions"), names("objects"));
        for (t, v) in &rec.labels {
            if v.get("kind").and_then(|k| k.as_str()) != Some("intent") {
                continue;
            }
            for (key, known) in [("region", &regions), ("object", &objects)] {
                if let Some(n) = v[key].as_str() {
                    if !known.contains(&n) {
                        return Err(format!(
                            "topic {}: the intent label at t = {} s names {key} {n:?}, which the scene message does not list (its {key}s: {})",
                            tp.labels,
                            secs(*t),
                            known.join(", ")
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

fn read_snapshot(
    bag: &BagReader,
    path: &Path,
    s: &InputSettings,
    tf: &TfTree,
    t0: i64,
    warnings: &mut Vec<String>,
) -> Result<Option<Snapshot>, RecordingError> {
    let tp = &s.topics;
    let Some(color_type) = type_of(bag, &tp.color) else {
        let present: Vec<&str> = bag.topics().iter().map(|t| t.topic.as_str()).collect();
        return Err(rerr(
            path,
            format!(
                "topic {} (sensor_msgs/msg/Image or CompressedImage) is missing, and the manipulation phase needs its snapshot (set its name under [input.topics]); topics present: {}",
                tp.color,
                present.join(", ")
            ),
        ));
    };
    // The colour frame: the last at or before t0 (else the first after it).
    let (t_rgb, frame, rgb) = if color_type == Image::TYPE {
        let msgs = read::<Image>(bag, path, &tp.color, false)?;
        let Some((_, m)) = pick(&msgs, |m| stamp_ns(&m.header.stamp), t0) else {
            return Ok(None);
        };
        let d =
            crate::image_to_rgb8(m).map_err(|e| rerr(path, format!("topic {}: {e}", tp.color)))?;
        (
            stamp_ns(&m.header.stamp),
            m.header.frame_id.clone(),
            RgbImage {
                width: d.width,
                height: d.height,
                data: d.pixels,
            },
        )
    } else if color_type == CompressedImage::TYPE {
        let msgs = read::<CompressedImage>(bag, path, &tp.color, false)?;
        let Some((_, m)) = pick(&msgs, |m| stamp_ns(&m.header.stamp), t0) else {
            return Ok(None);
        };
        let d = crate::compressed_to_rgb8(m)
            .map_err(|e| rerr(path, format!("topic {}: {e}", tp.color)))?;
        (
            stamp_ns(&m.header.stamp),
            m.header.frame_id.clone(),
            RgbImage {
                width: d.width,
                height: d.height,
                data: d.pixels,
            },
        )
    } else {
        return Err(rerr(
            path,
            format!(
                "topic {}: type {color_type}; expected {} or {}",
                tp.color,
                Image::TYPE,
                CompressedImage::TYPE
            ),
        ));
    };
    // The depth frame nearest in time to the colour frame.
    let Some((depth, depth_image_frame)) = read_depth(bag, path, &tp.depth, t_rgb)? else {
        warnings.push(format!("topic {} holds no depth image", tp.depth));
        return Ok(None);
    };
    let infos = read::<CameraInfo>(bag, path, &tp.color_info, false)?;
    let Some((_, ci)) = infos
        .iter()
        .min_by_key(|(_, m)| (stamp_ns(&m.header.stamp) - t_rgb).unsigned_abs())
    else {
        return Err(rerr(
            path,
            format!("topic {} holds no message", tp.color_info),
        ));
    };
    let k = intrinsics(ci);
    if !(k.fx > 0.0 && k.fy > 0.0 && k.fx.is_finite() && k.fy.is_finite()) {
        return Err(rerr(
            path,
            format!(
                "topic {}: K has f_x = {}, f_y = {}; expected positive focal lengths",
                tp.color_info, k.fx, k.fy
            ),
        ));
    }
    if (k.width, k.height) != (rgb.width, rgb.height) {
        return Err(rerr(
            path,
            format!(
                "topic {}: camera is {}×{} but the colour image is {}×{}",
                tp.color_info, k.width, k.height, rgb.width, rgb.height
            ),
        ));
    }
    let cam_frame = if frame.is_empty() {
        ci.header.frame_id.clone()
    } else {
        frame
    };
    let depth = depth_in_colour(
        bag,
        path,
        s,
        tf,
        DepthFrame {
            depth,
            frame: depth_image_frame,
            t_rgb,
        },
        (ci, &k, &cam_frame),
    )?;
    let Some(pose) = tf.lookup(&s.map_frame, &cam_frame, t_rgb) else {
        return Err(rerr(
            path,
            format!(
                "topic {}: camera frame {cam_frame:?}, but TF has no chain from {:?} to it",
                tp.color, s.map_frame
            ),
        ));
    };
    Ok(Some(Snapshot {
        t_ns: t_rgb,
        rgb,
        depth,
        intrinsics: k,
        pose,
    }))
}

/// A depth image and its optical frame (from its header), with the colour frame's stamp.
struct DepthFrame {
    depth: DepthImage,
    frame: String,
    t_rgb: i64,
}

/// The depth frame on `topic` nearest in time to `t_rgb`, in millimetres, with its header's
/// `frame_id`: a `sensor_msgs/Image` (16UC1, mono16 or 32FC1) or a `compressedDepth`
/// `sensor_msgs/CompressedImage`. `None` when the topic holds no message.
fn read_depth(
    bag: &BagReader,
    path: &Path,
    topic: &str,
    t_rgb: i64,
) -> Result<Option<(DepthImage, String)>, RecordingError> {
    let nearest =
        |stamps: &[i64]| (0..stamps.len()).min_by_key(|&i| (stamps[i] - t_rgb).unsigned_abs());
    let to_depth = |d: crate::DecodedImage<u16>| DepthImage {
        width: d.width,
        height: d.height,
        mm: d.pixels,
    };
    if type_of(bag, topic) == Some(CompressedImage::TYPE) {
        let msgs = read::<CompressedImage>(bag, path, topic, false)?;
        let stamps: Vec<i64> = msgs
            .iter()
            .map(|(_, m)| stamp_ns(&m.header.stamp))
            .collect();
        let Some(i) = nearest(&stamps) else {
            return Ok(None);
        };
        let m = &msgs[i].1;
        if !crate::compressed_depth::is_compressed_depth(&m.format) {
            return Err(rerr(
                path,
                format!(
                    "topic {topic}: CompressedImage format {:?}; expected a compressedDepth depth image (\"16UC1; compressedDepth png\", \"32FC1; compressedDepth png\" or rvl)",
                    m.format
                ),
            ));
        }
        let d = crate::compressed_depth::compressed_depth_to_mm(m)
            .map_err(|e| rerr(path, format!("topic {topic}: {e}")))?;
        return Ok(Some((to_depth(d), m.header.frame_id.clone())));
    }
    if let Some(ty) = type_of(bag, topic).filter(|&t| t != Image::TYPE) {
        return Err(rerr(
            path,
            format!(
                "topic {topic}: type {ty}; expected {} or {} (compressedDepth)",
                Image::TYPE,
                CompressedImage::TYPE
            ),
        ));
    }
    let depths = read::<Image>(bag, path, topic, false)?;
    let stamps: Vec<i64> = depths
        .iter()
        .map(|(_, m)| stamp_ns(&m.header.stamp))
        .collect();
    let Some(i) = nearest(&stamps) else {
        return Ok(None);
    };
    let dm = &depths[i].1;
    let depth = match dm.encoding.as_str() {
        "16UC1" | "mono16" => {
            crate::image_to_depth_mm(dm).map_err(|e| rerr(path, format!("topic {topic}: {e}")))?
        }
        "32FC1" => {
            let d = crate::image_to_depth_m(dm)
                .map_err(|e| rerr(path, format!("topic {topic}: {e}")))?;
            crate::DecodedImage {
                width: d.width,
                height: d.height,
                pixels: d
                    .pixels
                    .iter()
                    .map(|&m| {
                        let mm = (m as f64 * 1000.0).round();
                        if mm.is_finite() && mm > 0.0 && mm < 65535.0 {
                            mm as u16
                        } else {
                            0
                        }
                    })
                    .collect(),
            }
        }
        other => {
            return Err(rerr(
                path,
                format!(
                    "topic {topic}: depth encoding {other:?}; expected 16UC1 (mm) or 32FC1 (m)"
                ),
            ))
        }
    };
    Ok(Some((to_depth(depth), dm.header.frame_id.clone())))
}

/// The depth image in the colour camera: as is when it is aligned to colour, else registered
/// ([`crate::depth_registration::register_depth`]) with the depth camera_info's intrinsics and
/// the depth → colour extrinsic from TF, as `[input] register_depth` says. `colour` is the colour
/// camera_info, its intrinsics and the colour optical frame.
fn depth_in_colour(
    bag: &BagReader,
    path: &Path,
    s: &InputSettings,
    tf: &TfTree,
    d: DepthFrame,
    colour: (&CameraInfo, &Intrinsics, &str),
) -> Result<DepthImage, RecordingError> {
    let tp = &s.topics;
    let (ci, kc, colour_frame) = colour;
    let infos = read::<CameraInfo>(bag, path, &tp.depth_info, true)?;
    let di = infos
        .iter()
        .min_by_key(|(_, m)| (stamp_ns(&m.header.stamp) - d.t_rgb).unsigned_abs())
        .map(|(_, m)| m);
    let register = match s.register_depth {
        RegisterDepth::Never => false,
        RegisterDepth::Always => true,
        RegisterDepth::Auto => di.is_some_and(|di| di.header.frame_id != ci.header.frame_id),
    };
    if !register {
        if (d.depth.width, d.depth.height) != (kc.width, kc.height) {
            return Err(rerr(
                path,
                format!(
                    "topic {}: depth is {}×{} but the colour image is {}×{}; expected depth aligned to colour (or a depth camera_info on {} in another frame, or [input] register_depth = \"always\")",
                    tp.depth, d.depth.width, d.depth.height, kc.width, kc.height, tp.depth_info
                ),
            ));
        }
        return Ok(d.depth);
    }
    let Some(di) = di else {
        return Err(rerr(
            path,
            format!(
                "register_depth = \"always\" needs the depth camera_info, but topic {} ({}) is missing or empty",
                tp.depth_info,
                CameraInfo::TYPE
            ),
        ));
    };
    let kd = intrinsics(di);
    if !(kd.fx > 0.0 && kd.fy > 0.0 && kd.fx.is_finite() && kd.fy.is_finite()) {
        return Err(rerr(
            path,
            format!(
                "topic {}: K has f_x = {}, f_y = {}; expected positive focal lengths",
                tp.depth_info, kd.fx, kd.fy
            ),
        ));
    }
    if (kd.width, kd.height) != (d.depth.width, d.depth.height) {
        return Err(rerr(
            path,
            format!(
                "topic {}: camera is {}×{} but the depth image on {} is {}×{}",
                tp.depth_info, kd.width, kd.height, tp.depth, d.depth.width, d.depth.height
            ),
        ));
    }
    let depth_frame = if d.frame.is_empty() {
        di.header.frame_id.as_str()
    } else {
        d.frame.as_str()
    };
    let Some(color_from_depth) = tf.lookup(colour_frame, depth_frame, d.t_rgb) else {
        return Err(rerr(
            path,
            format!(
                "registering depth into colour: no transform between {depth_frame:?} and {colour_frame:?} on {} or {} (expected the RealSense chain through camera_link)",
                tp.tf_static, tp.tf
            ),
        ));
    };
    Ok(crate::depth_registration::register_depth(
        &d.depth,
        &kd,
        &color_from_depth,
        kc,
    ))
}

/// The last message stamped at or before t0 (the snapshot stored during the scan), else the
/// first one after it.
fn pick<T>(msgs: &[(u64, T)], stamp: impl Fn(&T) -> i64, t0: i64) -> Option<&(u64, T)> {
    msgs.iter()
        .filter(|(_, m)| stamp(m) <= t0)
        .max_by_key(|(_, m)| stamp(m))
        .or_else(|| msgs.iter().min_by_key(|(_, m)| stamp(m)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::geometry_msgs::{Transform, Vector3 as RVec};
    use crate::msgs::std_msgs::Header;

    fn tfs(parent: &str, child: &str, t: i64, xyz: [f64; 3], yaw: f64) -> TransformStamped {
        let q = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        TransformStamped {
            header: Header {
                stamp: crate::msgs::builtin_interfaces::Time {
                    sec: (t / 1_000_000_000) as i32,
                    nanosec: (t % 1_000_000_000) as u32,
                },
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            transform: Transform {
                translation: RVec {
                    x: xyz[0],
                    y: xyz[1],
                    z: xyz[2],
                },
                rotation: Quaternion {
                    x: q.i,
                    y: q.j,
                    z: q.k,
                    w: q.w,
                },
            },
        }
    }

    #[test]
    fn tf_chains_interpolate_and_invert() {
        let mut tf = TfTree::default();
        // map → odom static (1, 0, 0), odom → base at t = 0: (0,0,0), at t = 1 s: (2, 0, 0) yawed 90°.
        tf.add(&tfs("map", "odom", 0, [1.0, 0.0, 0.0], 0.0), true)
            .unwrap();
        tf.add(&tfs("odom", "base_link", 0, [0.0, 0.0, 0.0], 0.0), false)
            .unwrap();
        tf.add(
            &tfs(
                "odom",
                "base_link",
                1_000_000_000,
                [2.0, 0.0, 0.0],
                std::f64::consts::FRAC_PI_2,
            ),
            false,
        )
        .unwrap();
        tf.add(&tfs("base_link", "camera", 0, [0.1, 0.0, 1.0], 0.0), true)
            .unwrap();
        tf.sort();
        // At t = 0.5 s: base at odom (1, 0, 0) yawed 45°, so at map (2, 0, 0).
        let b = tf.lookup("map", "base_link", 500_000_000).unwrap();
        assert!((b.translation.vector - Vector3::new(2.0, 0.0, 0.0)).norm() < 1e-12);
        assert!((b.rotation.euler_angles().2 - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
        // Camera at t = 1 s: base (3, 0, 0) yawed 90°, camera 0.1 m ahead → (3, 0.1, 1).
        let c = tf.lookup("map", "camera", 1_000_000_000).unwrap();
        assert!((c.translation.vector - Vector3::new(3.0, 0.1, 1.0)).norm() < 1e-12);
        // Beyond the last sample the last one holds; the inverse lookup inverts.
        let c2 = tf.lookup("map", "camera", 5_000_000_000).unwrap();
        assert_eq!(c, c2);
        let inv = tf.lookup("camera", "map", 1_000_000_000).unwrap();
        assert!(((inv * c).translation.vector).norm() < 1e-12);
        assert!(tf.lookup("map", "nowhere", 0).is_none());
        // A second parent is refused.
        assert!(tf
            .add(&tfs("map", "base_link", 0, [0.0; 3], 0.0), false)
            .is_err());
    }
}
