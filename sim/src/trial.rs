//! One simulated trial in memory (paper §"Experimental Tasks": one participant doing one task,
//! with everything that was recorded): the map, the odometry, the TCP stream, the scan views and
//! the snapshot, the events, and the ground truth that the paper's annotators made from the task
//! instructions. The recorder converts it into rosbag2 messages.

use guider_core::grid::OccupancyGrid;
use guider_core::observation::{OdomSample, TcpSample};
use guider_core::vision::{DepthImage, Intrinsics, Pose, RgbImage};
use guider_render::Scene;

use crate::artefacts::Artefact;

/// One base odometry sample (nav_msgs/Odometry: pose in the map frame, twist in base_link).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdomState {
    /// Time (ns since the trial start).
    pub t_ns: i64,
    /// x (m, map frame).
    pub x: f64,
    /// y (m, map frame).
    pub y: f64,
    /// Heading (rad from map +x).
    pub yaw: f64,
    /// Forward velocity (m/s, base_link).
    pub vx_body: f64,
    /// Lateral velocity (m/s, base_link).
    pub vy_body: f64,
    /// Yaw rate (rad/s).
    pub wz: f64,
}

impl OdomState {
    /// Planar speed (m/s).
    pub fn speed(&self) -> f64 {
        self.vx_body.hypot(self.vy_body)
    }

    /// The sample as guider_core sees it: map-frame position and map-frame velocity.
    pub fn to_core(&self) -> OdomSample {
        let (s, c) = self.yaw.sin_cos();
        OdomSample {
            t_ns: self.t_ns,
            x: self.x,
            y: self.y,
            vx: c * self.vx_body - s * self.vy_body,
            vy: s * self.vx_body + c * self.vy_body,
            yaw: Some(self.yaw),
        }
    }
}

/// One TCP sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TcpState {
    /// Time (ns since the trial start).
    pub t_ns: i64,
    /// TCP position in the map frame (m).
    pub p_map: [f64; 3],
    /// TCP position in base_link (m).
    pub p_base: [f64; 3],
    /// TCP orientation in base_link, `[qx, qy, qz, qw]` (tool z axis pointing down, turned
    /// about the vertical towards the reach direction).
    pub q_base: [f64; 4],
}

impl TcpState {
    /// The sample in the map frame, as guider_core's TCP stream.
    pub fn to_core_map(&self) -> TcpSample {
        TcpSample {
            t_ns: self.t_ns,
            p: self.p_map,
        }
    }
}

/// One camera view of the scan (or the snapshot).
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// Capture time (ns since the trial start).
    pub t_ns: i64,
    /// Camera optical frame in the map (`p_map = pose · p_cam`).
    pub camera_in_map: Pose,
    /// Camera optical frame in base_link.
    pub camera_in_base: Pose,
    /// Intrinsics of both images.
    pub intrinsics: Intrinsics,
    /// Colour image (the snapshot always; scan views only with `scan.rgb_all_views`).
    pub rgb: Option<RgbImage>,
    /// Raw depth (mm, 0 = no reading) with noise and artefacts, aligned to the colour image.
    pub depth: DepthImage,
    /// The artefacts put into this view.
    pub artefacts: Vec<Artefact>,
}

/// A region as the trial reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct RegionTruth {
    /// Name.
    pub name: String,
    /// `[x_min, y_min, x_max, y_max]` in the map frame (m).
    pub rect: [f64; 4],
    /// Where the robot works at its table (x, y, yaw).
    pub approach: [f64; 3],
    /// The table's name.
    pub table: String,
}

/// A timestamped event (std_msgs/String with JSON on the recorder's event topic).
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// Time (ns since the trial start).
    pub t_ns: i64,
    /// `nav_contact`, `scan_start`, `scan_end`, `cue`, `reaction` (the operator starts acting
    /// on a cue), `grasp_command`, or `arrival` (at a goal that a cue then redirects from).
    pub name: String,
    /// Details as JSON (e.g. a cue's name and new goal).
    pub detail: serde_json::Value,
}

impl Event {
    /// The `reaction` event: at `t_ns` the simulated operator starts acting on cue `cue` given
    /// at `cue_ns` (the instant the behaviour changes: t_cue + the reaction delay, on the
    /// odometry grid in navigation, to the nanosecond in manipulation), heading for `region`
    /// and `object` (the goal the ground truth switched to at the cue; `object` null when the
    /// cue names none). Detail: `{"cue", "cue_ns", "region", "object"}`.
    pub fn reaction(
        t_ns: i64,
        cue: &str,
        cue_ns: i64,
        region: &str,
        object: Option<&str>,
    ) -> Event {
        Event {
            t_ns,
            name: "reaction".into(),
            detail: serde_json::json!({
                "cue": cue,
                "cue_ns": cue_ns,
                "region": region,
                "object": object,
            }),
        }
    }

    /// The event as one JSON object `{"t_ns", "name", "detail"}` (the payload of a
    /// std_msgs/String on the event topic).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({ "t_ns": self.t_ns, "name": self.name, "detail": self.detail })
    }
}

/// A change of the intended goal: the ground truth is a step function, `truth[i]` holding from
/// its `t_ns` until the next one's.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthChange {
    /// Time (ns since the trial start): 0 for the instruction at the start, the cue's time after.
    pub t_ns: i64,
    /// The intended region.
    pub region: String,
    /// The intended object (`None` while only a region is instructed).
    pub object: Option<String>,
}

impl TruthChange {
    /// The change as JSON `{"t_ns", "region", "object"}` (`object` null while only a region is
    /// intended).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({ "t_ns": self.t_ns, "region": self.region, "object": self.object })
    }
}

/// Ground truth of one object on the goal table.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthObject {
    /// Name.
    pub name: String,
    /// Region.
    pub region: String,
    /// Mean map-frame position of its surface points visible in the snapshot (noise-free), `None`
    /// when the snapshot does not see it.
    pub centroid_map: Option<[f64; 3]>,
    /// Snapshot pixels that see it.
    pub visible_pixels: usize,
    /// Grasp point (map frame, m).
    pub grasp_point_map: [f64; 3],
    /// Smallest horizontal width (m).
    pub min_width: f64,
    /// True feasibility for the gripper: `min_width ≤ jaw_opening − clearance`.
    pub feasible: bool,
}

impl TruthObject {
    /// The object's ground truth as JSON (every field, `centroid_map` null when not visible).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "name": self.name,
            "region": self.region,
            "centroid_map": self.centroid_map,
            "visible_pixels": self.visible_pixels,
            "grasp_point_map": self.grasp_point_map,
            "min_width": self.min_width,
            "feasible": self.feasible,
        })
    }
}

/// One simulated trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// Participant index (from 1).
    pub participant: u32,
    /// The participant's style name.
    pub style: String,
    /// Task name.
    pub task: String,
    /// Study seed.
    pub seed: u64,
    /// World name.
    pub world_name: String,
    /// The occupancy grid (nav_msgs/OccupancyGrid values).
    pub map: OccupancyGrid,
    /// The world's regions.
    pub regions: Vec<RegionTruth>,
    /// Odometry period (ns).
    pub odom_period_ns: i64,
    /// TCP period (ns).
    pub tcp_period_ns: i64,
    /// Base odometry over the whole trial.
    pub odom: Vec<OdomState>,
    /// TCP samples from `scan_end` (teleoperation resumes) to the end.
    pub tcp: Vec<TcpState>,
    /// base_link → camera optical frame of the snapshot.
    pub camera_mount: Pose,
    /// The scan views, in capture order.
    pub scan: Vec<View>,
    /// The first RGB frame with its raw depth (= `scan[0]` with its colour image).
    pub snapshot: View,
    /// The snapshot's ground-truth labels: per pixel 0 (nothing) or i + 1 for `scene.objects[i]`.
    pub snapshot_labels: Vec<u16>,
    /// Events in time order.
    pub events: Vec<Event>,
    /// Intended region and object over time.
    pub truth: Vec<TruthChange>,
    /// Every object on the goal table.
    pub objects: Vec<TruthObject>,
    /// The goal table's scene (map frame): table top, floor, objects.
    pub scene: Scene,
    /// End of the trial (ns).
    pub end_ns: i64,
}

impl Trial {
    /// The first event with this name.
    pub fn event(&self, name: &str) -> Option<&Event> {
        self.events.iter().find(|e| e.name == name)
    }

    /// The events with this name.
    pub fn events_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Event> + 'a {
        self.events.iter().filter(move |e| e.name == name)
    }

    /// The intended (region, object) at time `t_ns`.
    pub fn truth_at(&self, t_ns: i64) -> Option<&TruthChange> {
        self.truth.iter().rev().find(|c| c.t_ns <= t_ns)
    }
}
