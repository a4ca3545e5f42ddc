//! `guider replay TRIAL.mcap [--config C] --out DIR`: one recording, simulated or real, through
//! the dual-phase pipeline (issue 5, items 1 and 2).
//!
//! The navigation layers run for the whole recording on the odometry; the stored RGB-D snapshot
//! fires perception (its objects placed in the map frame through TF at the snapshot); from the
//! manipulation start the end-effector layer runs on the TCP stream, also in the map frame. Both
//! layers keep updating to the end. The intent timeline is read at every tick: the Synergy Map's
//! peak and the region holding it, every object's probability and the predicted object, beside
//! the ground truth of that moment when the recording carries labels.
//!
//! Perceived objects are anonymous; for scoring each takes the name of the nearest true object
//! (its visible-surface centroid from the labels) within [`MATCH_RADIUS`], one to one, nearest
//! pairs first. A true object left unmatched is one that perception missed.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use guider_core::grid::MapContext;
use guider_core::region::{Region, Shape};
use guider_core::{GridBelief, Output, Pipeline, PortKind, Streams};

use guider_bag::recording::{read_recording, InputSettings, Recording};

use crate::error::out_err;
use crate::{ConfigSource, EvalError};

/// Largest distance between a perceived and a true object's centroid for a match (m).
pub const MATCH_RADIUS: f64 = 0.05;

/// One row of the intent timeline.
#[derive(Debug, Clone, PartialEq)]
pub struct TimelineRow {
    /// Tick time (ns).
    pub t_ns: i64,
    /// The area belief's peak (map frame, m) and value.
    pub nav: Option<([f64; 2], f32)>,
    /// The region GUIDER's area readout names (`[readout] region`); `None` when it names none,
    /// before its first update, or on a tie.
    pub nav_region: Option<String>,
    /// Whether the area readout was tied (several regions, or a region and none, at the maximum).
    pub nav_tied: bool,
    /// The intended region (ground truth, switching at the cue: the recorded labels).
    pub truth_region: Option<String>,
    /// The predicted object (the unique arg-max of the object belief), by its scoring name.
    pub object: Option<String>,
    /// Whether the object belief was tied for its maximum.
    pub object_tied: bool,
    /// The intended object (ground truth, switching at the cue).
    pub truth_object: Option<String>,
    /// The intended (region, object) when the target switches at the operator's reaction
    /// instead (`[metrics] label_switch = "reaction"`); `None` when the recording has no
    /// `reaction` events.
    pub truth_reaction: Option<(Option<String>, Option<String>)>,
    /// Every object's probability, in [`Replay::objects`] order (empty before the snapshot).
    pub p: Vec<f64>,
    /// The prediction of each compared method (`[readout.compare]`, in [`Replay::methods`]
    /// order): a region name (navigation) or an object's scoring name (manipulation).
    pub compare: Vec<Option<String>>,
    /// Whether each compared method's belief was tied for its maximum.
    pub compare_tied: Vec<bool>,
}

/// What one replay produced.
#[derive(Debug, Clone)]
pub struct Replay {
    /// The recording as read (shared: an ablation replays one recording with many plans).
    pub recording: Arc<Recording>,
    /// Scoring names of the perceived objects (matched true name, or the perception id).
    pub objects: Vec<String>,
    /// Perception id → scoring name.
    pub names: BTreeMap<String, String>,
    /// True objects perception missed.
    pub missed: Vec<String>,
    /// The timeline, one row per tick.
    pub timeline: Vec<TimelineRow>,
    /// The regions used for the area readout.
    pub regions: Vec<Region>,
    /// Warnings worth a line on stderr.
    pub warnings: Vec<String>,
    /// Dense area belief at the start, at the manipulation hand-over and at the end.
    pub beliefs: Vec<(String, Vec<f32>)>,
    /// The compared methods: (name, phase).
    pub methods: Vec<(String, guider_core::Phase)>,
}

impl Replay {
    /// A tick time as `timeline.csv` gives it: seconds since the recording's start.
    pub fn secs(&self, t_ns: i64) -> f64 {
        (t_ns - self.recording.start_ns) as f64 * 1e-9
    }
}

/// The regions and true objects the labels' scene message describes.
fn scene_of(rec: &Recording) -> (Vec<Region>, Vec<(String, [f64; 3])>) {
    let Some(scene) = rec.scene() else {
        return (Vec::new(), Vec::new());
    };
    let regions = scene["regions"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|r| {
                    let b: Vec<f64> = r["box"]
                        .as_array()?
                        .iter()
                        .filter_map(|v| v.as_f64())
                        .collect();
                    (b.len() == 4).then(|| Region {
                        name: r["name"].as_str().unwrap_or("?").to_string(),
                        shape: Shape::Box([b[0], b[1], b[2], b[3]]),
                    })
                })
                .collect()
        })
        .unwrap_or_default();
    let objects = scene["objects"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|o| {
                    let c: Vec<f64> = o["centroid"]
                        .as_array()?
                        .iter()
                        .filter_map(|v| v.as_f64())
                        .collect();
                    (c.len() == 3).then(|| {
                        (
                            o["name"].as_str().unwrap_or("?").to_string(),
                            [c[0], c[1], c[2]],
                        )
                    })
                })
                .collect()
        })
        .unwrap_or_default();
    (regions, objects)
}

/// Where a recording comes from: the scene message's `participant`, `task`, `seed`, `world`
/// and `style` (a simulated trial's identity), as strings; empty for a recording without them.
pub fn provenance_of(rec: &Recording) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    if let Some(scene) = rec.scene() {
        for k in ["participant", "task", "seed", "world", "style"] {
            match &scene[k] {
                serde_json::Value::String(s) => {
                    out.insert(k.to_string(), s.clone());
                }
                serde_json::Value::Number(n) => {
                    out.insert(k.to_string(), n.to_string());
                }
                _ => {}
            }
        }
    }
    out
}

/// Nearest pairs first, one to one, within `radius`: perceived index → true index.
pub fn match_objects(
    perceived: &[[f64; 3]],
    truth: &[[f64; 3]],
    radius: f64,
) -> BTreeMap<usize, usize> {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, p) in perceived.iter().enumerate() {
        for (j, t) in truth.iter().enumerate() {
            let d = (0..3).map(|k| (p[k] - t[k]).powi(2)).sum::<f64>().sqrt();
            if d <= radius {
                pairs.push((d, i, j));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut out = BTreeMap::new();
    let mut taken = vec![false; truth.len()];
    for (_, i, j) in pairs {
        if !out.contains_key(&i) && !taken[j] {
            out.insert(i, j);
            taken[j] = true;
        }
    }
    out
}

/// One change of the intended target: (time, region, object).
type TruthChange = (i64, Option<String>, Option<String>);

/// The intended-target changes of a recording (its `intent` labels, in time order) under a label
/// switch: at the cue as recorded, or moved to the operator's reaction (the `reaction` event
/// whose `cue_ns` is the change's time; a change without one stays). `None` for `reaction` when
/// the recording has `cue` events but no `reaction` event (`detail.cue_ns` names the cue it
/// answers); a recording without cues has the same labels under both.
pub fn truth_changes(
    rec: &Recording,
    switch: crate::metrics::LabelSwitch,
) -> Option<Vec<TruthChange>> {
    let mut changes: Vec<TruthChange> = rec
        .labels
        .iter()
        .filter(|(_, v)| v.get("kind").and_then(|k| k.as_str()) == Some("intent"))
        .map(|(t, v)| {
            (
                *t,
                v["region"].as_str().map(str::to_string),
                v["object"].as_str().map(str::to_string),
            )
        })
        .collect();
    if switch == crate::metrics::LabelSwitch::Reaction {
        let reactions: BTreeMap<i64, i64> = rec
            .events
            .iter()
            .filter(|(_, v)| v["event"] == "reaction")
            .filter_map(|(t, v)| v["detail"]["cue_ns"].as_i64().map(|c| (c, *t)))
            .collect();
        if reactions.is_empty() {
            // No cue, nothing to move: the labels are the same under both switches. A recording
            // with cues but no reactions cannot say when the operator reacted.
            let cues = rec.events.iter().any(|(_, v)| v["event"] == "cue");
            return (!cues).then_some(changes);
        }
        for c in &mut changes {
            if let Some(&t) = reactions.get(&c.0) {
                c.0 = t;
            }
        }
        // A reaction never precedes its cue; a stable sort keeps the recorded order of changes
        // that land on one instant.
        changes.sort_by_key(|c| c.0);
    }
    Some(changes)
}

/// The ground truth (region, object) at time t: the last change at or before t.
fn truth_at(changes: &[TruthChange], t: i64) -> (Option<String>, Option<String>) {
    let k = changes.partition_point(|c| c.0 <= t);
    k.checked_sub(1)
        .map(|i| (changes[i].1.clone(), changes[i].2.clone()))
        .unwrap_or((None, None))
}

/// What a belief over labels predicts, by label name, and whether it was tied.
fn read_pick(
    b: &guider_core::ObjectBelief,
    name: impl Fn(&str) -> String,
) -> (Option<String>, bool) {
    match b.pick() {
        guider_core::Pick::One(i) => (Some(name(&b.ids[i])), false),
        guider_core::Pick::Tie => (None, true),
        guider_core::Pick::Silent => (None, false),
    }
}

/// Replays one recording with a plan.
pub fn replay(
    source: &ConfigSource,
    trial: &Path,
    config: Option<&Path>,
) -> Result<Replay, EvalError> {
    let plan = source.load(config)?;
    let rec = read_trial(trial, &plan)?;
    replay_plan(&rec, plan, trial)
}

/// Reads a trial the way `plan`'s `[input]` section says.
pub fn read_trial(trial: &Path, plan: &guider_core::Plan) -> Result<Arc<Recording>, EvalError> {
    let input = InputSettings::from_plan(plan)?;
    let rec = read_recording(trial, &input).map_err(|e| EvalError::Usage(e.to_string()))?;
    Ok(Arc::new(rec))
}

/// The recording's odometry, TCP and snapshot streams.
fn streams_of(rec: &Recording, trial: &Path) -> Result<Streams, EvalError> {
    let snapshots: Vec<_> = rec.snapshot.iter().cloned().map(Arc::new).collect();
    Streams::new(rec.odom.clone(), rec.tcp.clone())
        .and_then(|s| s.with_snapshots(snapshots))
        .map_err(|m| EvalError::Usage(format!("{}: {m}", trial.display())))
}

/// Runs only the object-list stage of `plan` (`readout.detections`) and its upstream over a
/// recording, and returns its answer at each of its firings: what
/// [`guider_core::Plan::replace_with_recorded`] hands to plans that share this perception.
pub fn record_detections(
    rec: &Recording,
    mut plan: guider_core::Plan,
    trial: &Path,
) -> Result<Vec<guider_core::perception::Detections>, EvalError> {
    let Some(det) = plan.detections else {
        return Ok(Vec::new());
    };
    plan.retain_upstream_of(&[det]);
    let det = plan.detections.unwrap_or(det);
    let map_ctx = rec
        .map
        .clone()
        .map(|g| MapContext::new(g, plan.map.object_max_extent));
    let streams = streams_of(rec, trial)?;
    let mut pipeline = Pipeline::new(plan);
    pipeline
        .setup(map_ctx.as_ref(), None)
        .map_err(|e| EvalError::Run(e.to_string()))?;
    let mut out = Vec::new();
    pipeline.run(&streams, |r, p| -> Result<(), EvalError> {
        if r.fired[det] {
            if let Output::Detections(d) = p.handle(det).output() {
                out.push(d.clone());
            }
        }
        Ok(())
    })?;
    Ok(out)
}

/// The library's one-call replay (issue 15, item 7): reads the recording at `trial` (one
/// .mcap file or a rosbag2 folder) with the plan's `[input]` and runs it through the plan, every
/// observation known in advance. [`replay_plan_fed`] with [`guider_core::Feed::Stepped`] gives
/// the same replay one observation at a time through `Pipeline::step`;
/// `tests/it/stepping.rs` holds the two to byte-identical outputs.
///
/// # Errors
/// A recording that cannot be read as a trial, or a pipeline that fails on it.
pub fn run_recording(trial: &Path, plan: guider_core::Plan) -> Result<Replay, EvalError> {
    let rec = read_trial(trial, &plan)?;
    replay_plan(&rec, plan, trial)
}

/// Replays a recording already read (from `trial`, named in messages) with a plan.
pub fn replay_plan(
    rec: &Arc<Recording>,
    plan: guider_core::Plan,
    trial: &Path,
) -> Result<Replay, EvalError> {
    replay_plan_fed(rec, plan, trial, guider_core::Feed::Batch)
}

/// [`replay_plan`] with the recording reaching the pipeline as `feed` says: all at once, or one
/// observation at a time through `Pipeline::step` (the same replay, a test checks).
pub fn replay_plan_fed(
    rec: &Arc<Recording>,
    plan: guider_core::Plan,
    trial: &Path,
    feed: guider_core::Feed,
) -> Result<Replay, EvalError> {
    replay_plan_observed(rec, plan, trial, feed, &mut |_| Ok(()))
}

/// What a replay shows an observer at one tick ([`replay_plan_observed`]), right after the
/// tick's timeline row is made.
pub struct TickView<'a> {
    /// The tick's row of the timeline.
    pub row: &'a TimelineRow,
    /// The Synergy Map (the area stage's belief) when the row's peak was read from it anew: at
    /// the first tick and at every tick the area stage fired; `None` at the other ticks.
    pub area_update: Option<&'a dyn GridBelief>,
    /// Scoring names of the perceived objects, the order of [`TimelineRow::p`] (empty before
    /// the snapshot is perceived).
    pub objects: &'a [String],
    /// Their centroids in the map frame (m), the same order.
    pub centroids: &'a [[f64; 3]],
}

impl std::fmt::Debug for TickView<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TickView")
            .field("row", self.row)
            .field("area_update", &self.area_update.map(|b| *b.geometry()))
            .field("objects", &self.objects)
            .field("centroids", &self.centroids)
            .finish()
    }
}

/// [`replay_plan_fed`], calling `observe` at every tick with what the replay read there (the
/// replay is the same whatever `observe` does; an error from it ends the replay with that error).
pub fn replay_plan_observed(
    rec: &Arc<Recording>,
    plan: guider_core::Plan,
    trial: &Path,
    feed: guider_core::Feed,
    observe: &mut dyn FnMut(&TickView<'_>) -> Result<(), EvalError>,
) -> Result<Replay, EvalError> {
    let rec = Arc::clone(rec);
    let mut warnings = rec.warnings.clone();
    let area = plan.area.ok_or_else(|| {
        EvalError::Usage(format!(
            "{}: key `readout.area`: missing; `guider replay` needs the area intent",
            plan.source.display()
        ))
    })?;
    let obj_stage = plan.objects;
    let region_stage = plan.region;
    if region_stage.is_none() {
        warnings.push(format!(
            "{}: no `[readout] region` stage: GUIDER's area intent names no region and its navigation phase scores as never correct",
            plan.source.display()
        ));
    }
    let det_stage = plan.detections;
    let cue_truth = truth_changes(&rec, crate::metrics::LabelSwitch::Cue).unwrap_or_default();
    let reaction_truth = truth_changes(&rec, crate::metrics::LabelSwitch::Reaction);
    let compared = plan.compare.clone();
    let grid = rec
        .map
        .clone()
        .ok_or_else(|| EvalError::Usage(format!("{}: no map", trial.display())))?;
    let map_ctx = MapContext::new(grid, plan.map.object_max_extent);
    let (scene_regions, truth_objects) = scene_of(&rec);
    // GUIDER's readout regions and the baselines' goals are separate keys; both default to the
    // regions the recording names.
    let regions = if plan.regions.is_empty() {
        scene_regions.clone()
    } else {
        plan.regions.clone()
    };
    let goals = if !plan.goals.is_empty() {
        plan.goals.clone()
    } else if !scene_regions.is_empty() {
        scene_regions
    } else {
        plan.regions.clone()
    };
    let streams = streams_of(&rec, trial)?;
    let mut pipeline = Pipeline::new(plan);
    pipeline.set_regions(regions.clone());
    pipeline.set_goals(goals);
    pipeline.set_provenance(provenance_of(&rec));
    pipeline
        .setup(Some(&map_ctx), None)
        .map_err(|e| EvalError::Run(e.to_string()))?;
    let g = *map_ctx.geometry();
    let handover = rec.manip_start_ns;
    let mut timeline = Vec::new();
    let mut beliefs: Vec<(String, Vec<f32>)> = Vec::new();
    let mut handover_taken = false;
    let mut last_nav: Option<([f64; 2], f32)> = None;
    let mut names_by_id: BTreeMap<String, String> = BTreeMap::new();
    let mut objects: Vec<String> = Vec::new();
    let mut centroids: Vec<[f64; 3]> = Vec::new();
    let mut missed: Vec<String> = Vec::new();
    let dense = |p: &Pipeline| -> Vec<f32> {
        let mut d = vec![0.0f32; g.len()];
        if let Some(b) = p.handle(area).grid() {
            b.write_dense(&mut d);
        }
        d
    };
    pipeline.run_fed(feed, &streams, |r, p| -> Result<(), EvalError> {
        if r.tick == 0 {
            beliefs.push(("start".into(), dense(p)));
        }
        if !handover_taken && handover.is_some_and(|h| r.t_ns >= h) {
            beliefs.push(("handover".into(), dense(p)));
            handover_taken = true;
        }
        // Perception's objects, named once they exist.
        if objects.is_empty() {
            if let Some(d) = det_stage.map(|i| p.handle(i)) {
                if let Output::Detections(d) = d.output() {
                    if !d.objects.is_empty() {
                        let perceived: Vec<[f64; 3]> =
                            d.objects.iter().map(|o| o.centroid).collect();
                        let truth: Vec<[f64; 3]> = truth_objects.iter().map(|t| t.1).collect();
                        let m = match_objects(&perceived, &truth, MATCH_RADIUS);
                        for (i, o) in d.objects.iter().enumerate() {
                            let name = m
                                .get(&i)
                                .map(|&j| truth_objects[j].0.clone())
                                .unwrap_or_else(|| o.id.clone());
                            names_by_id.insert(o.id.clone(), name.clone());
                            objects.push(name);
                            centroids.push(o.centroid);
                        }
                        let hit: Vec<usize> = m.values().copied().collect();
                        missed = (0..truth_objects.len())
                            .filter(|j| !hit.contains(j))
                            .map(|j| truth_objects[j].0.clone())
                            .collect();
                    }
                }
            }
        }
        // The peak (for the plots and `timeline.csv`) changes only when the area stage fires (the
        // Synergy Map's peak is kept by the layers, O(1)).
        let area_update = r.tick == 0 || r.fired[area];
        if area_update {
            let pk = p.handle(area).grid().and_then(|b| b.peak());
            last_nav = pk.map(|pk| (g.centre(pk.cell), pk.value));
        }
        let nav = last_nav;
        // GUIDER's area intent: the region its readout stage names (a tie names none).
        let (nav_region, nav_tied) = match region_stage.map(|i| p.handle(i)) {
            Some(h) => match h.output() {
                Output::Objects(b) => read_pick(b, str::to_string),
                _ => (None, false),
            },
            None => (None, false),
        };
        // A perception id's scoring name (the matched true object's, else the id).
        let scoring_name = |id: &str| -> String {
            names_by_id
                .get(id)
                .cloned()
                .unwrap_or_else(|| id.to_string())
        };
        let (mut object, mut object_tied, mut probs) = (None, false, Vec::new());
        if let Some(i) = obj_stage {
            if let Output::Objects(b) = p.handle(i).output() {
                if !b.p.is_empty() {
                    probs = vec![0.0; objects.len()];
                    for (id, &pv) in b.ids.iter().zip(&b.p) {
                        if let Some(k) = objects.iter().position(|o| *o == scoring_name(id)) {
                            probs[k] = pv;
                        }
                    }
                    (object, object_tied) = read_pick(b, scoring_name);
                }
            }
        }
        let (compare, compare_tied): (Vec<Option<String>>, Vec<bool>) = compared
            .iter()
            .map(|c| match p.handle(c.stage).output() {
                Output::Objects(b) => match c.phase {
                    guider_core::Phase::Navigation => read_pick(b, str::to_string),
                    guider_core::Phase::Manipulation => read_pick(b, scoring_name),
                },
                _ => (None, false),
            })
            .unzip();
        let (truth_region, truth_object) = truth_at(&cue_truth, r.t_ns);
        let truth_reaction = reaction_truth.as_deref().map(|c| truth_at(c, r.t_ns));
        timeline.push(TimelineRow {
            compare,
            compare_tied,
            t_ns: r.t_ns,
            nav,
            nav_region,
            nav_tied,
            truth_region,
            object,
            object_tied,
            truth_object,
            truth_reaction,
            p: probs,
        });
        if let Some(row) = timeline.last() {
            let area_handle = p.handle(area);
            observe(&TickView {
                row,
                area_update: if area_update {
                    area_handle.grid()
                } else {
                    None
                },
                objects: &objects,
                centroids: &centroids,
            })?;
        }
        Ok(())
    })?;
    beliefs.push(("end".into(), dense(&pipeline)));
    if rec.snapshot.is_some() && objects.is_empty() {
        warnings.push("perception found no object in the snapshot".into());
    }
    for i in 0..pipeline.plan().stages.len() {
        if pipeline.plan().stages[i].spec.output == PortKind::Detections {
            if let Output::Detections(d) = pipeline.handle(i).output() {
                warnings.extend(
                    d.warnings
                        .iter()
                        .map(|w| format!("stage `{}`: {w}", pipeline.plan().stages[i].name)),
                );
            }
        }
    }
    Ok(Replay {
        recording: rec,
        objects,
        names: names_by_id,
        missed,
        timeline,
        regions,
        warnings,
        beliefs,
        methods: compared
            .iter()
            .map(|c| (c.method.clone(), c.phase))
            .collect(),
    })
}

fn csv_field(s: Option<&str>) -> String {
    s.unwrap_or("").replace([',', '\n'], "_")
}

/// The scores of one phase of a replay for one predictor: the window [`start`, `end`], and per
/// tick the prediction, whether the belief was tied and the ground truth, chosen by `pick`;
/// `None` when the recording has no labels or the phase no window.
pub fn phase_scores(
    r: &Replay,
    start: Option<i64>,
    end: Option<i64>,
    pick: impl Fn(&TimelineRow) -> (Option<String>, bool, Option<String>),
    cfg: &crate::metrics::MetricsConfig,
) -> Option<Result<crate::metrics::PhaseScores, crate::metrics::MetricsError>> {
    use crate::metrics::{Tick, Window};
    let (start, end) = (start?, end?);
    let mut ticks: Vec<Tick<String>> = Vec::new();
    let mut tied: Vec<bool> = Vec::new();
    for row in &r.timeline {
        let (p, tie, t) = pick(row);
        if let Some(t) = t {
            ticks.push(Tick::new(row.t_ns, p, t));
            tied.push(tie);
        }
    }
    let last = ticks.iter().rfind(|t| t.t_ns <= end)?;
    let final_target = last.truth.clone();
    Some(crate::metrics::phase_scores(
        &ticks,
        &tied,
        Window::new(start, end),
        &final_target,
        cfg,
    ))
}

/// One scored (method, phase, label switch) of a replay.
#[derive(Debug, Clone, PartialEq)]
pub struct Scored {
    /// `guider` or a compared method's name.
    pub method: String,
    /// The phase.
    pub phase: guider_core::Phase,
    /// When the ground truth switches targets.
    pub labels: crate::metrics::LabelSwitch,
    /// Every reading's scores (an error when the phase's window is unusable).
    pub scores: Result<crate::metrics::PhaseScores, String>,
}

/// Every method's scores on its phases, under each label switch the recording supports (`cue`
/// always; `reaction` unless it has cues without `reaction` events): GUIDER on both phases, each compared method
/// on its own. Navigation runs from the start to `nav_contact` (the named region against the
/// intended one), manipulation from the manipulation start to `grasp_command` (the predicted
/// object against the intended one). Phases a recording cannot score (no labels, no window) are
/// left out.
pub fn score(r: &Replay, cfg: &crate::metrics::MetricsConfig) -> Vec<Scored> {
    use crate::metrics::LabelSwitch;
    use guider_core::Phase;
    let rec = &r.recording;
    let window = |phase: Phase| match phase {
        Phase::Navigation => (Some(rec.start_ns), rec.event("nav_contact")),
        Phase::Manipulation => (rec.manip_start_ns, rec.event("grasp_command")),
    };
    let truth = |row: &TimelineRow, phase: Phase, labels: LabelSwitch| {
        let (region, object) = match labels {
            LabelSwitch::Cue => (&row.truth_region, &row.truth_object),
            LabelSwitch::Reaction => match &row.truth_reaction {
                Some((region, object)) => (region, object),
                None => return None,
            },
        };
        match phase {
            Phase::Navigation => region.clone(),
            Phase::Manipulation => object.clone(),
        }
    };
    let has_reaction = r.timeline.iter().any(|row| row.truth_reaction.is_some());
    let mut out = Vec::new();
    for labels in LabelSwitch::ALL {
        if labels == LabelSwitch::Reaction && !has_reaction {
            continue;
        }
        for phase in [Phase::Navigation, Phase::Manipulation] {
            let (s, e) = window(phase);
            let m = phase_scores(
                r,
                s,
                e,
                |row| {
                    let (p, tied) = match phase {
                        Phase::Navigation => (row.nav_region.clone(), row.nav_tied),
                        Phase::Manipulation => (row.object.clone(), row.object_tied),
                    };
                    (p, tied, truth(row, phase, labels))
                },
                cfg,
            );
            if let Some(m) = m {
                out.push(Scored {
                    method: "guider".into(),
                    phase,
                    labels,
                    scores: m.map_err(|e| e.to_string()),
                });
            }
            for (k, (name, ph)) in r.methods.iter().enumerate() {
                if *ph != phase {
                    continue;
                }
                let m = phase_scores(
                    r,
                    s,
                    e,
                    |row| {
                        (
                            row.compare[k].clone(),
                            row.compare_tied[k],
                            truth(row, phase, labels),
                        )
                    },
                    cfg,
                );
                if let Some(m) = m {
                    out.push(Scored {
                        method: name.clone(),
                        phase,
                        labels,
                        scores: m.map_err(|e| e.to_string()),
                    });
                }
            }
        }
    }
    out
}

/// [`score`] as JSON: `{method: {phase: {rtcp_s, stability_pct, correct_at_end, tied_pct,
/// readings}}}` for the configured label switch, `rtcp_s` and `stability_pct` under the
/// configured readings and `readings` with every reading.
pub fn scores_json(scored: &[Scored], cfg: &crate::metrics::MetricsConfig) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    for s in scored.iter().filter(|s| s.labels == cfg.label_switch) {
        let v = match &s.scores {
            Ok(x) => serde_json::json!({
                "rtcp_s": x.rtcp(cfg.rtcp_reading),
                "stability_pct": x.stability(cfg.stability_from),
                "correct_at_end": x.correct_at_end,
                "tied_pct": x.tied_pct,
                "labels": s.labels.name(),
                "readings": x,
            }),
            Err(e) => serde_json::json!({"error": e}),
        };
        if let Some(o) = m
            .entry(s.method.clone())
            .or_insert_with(|| serde_json::json!({}))
            .as_object_mut()
        {
            o.insert(s.phase.name().to_string(), v);
        }
    }
    serde_json::Value::Object(m)
}

/// Writes `DIR/timeline.csv`, `DIR/metrics.json` (scored with `cfg`) and the plots.
pub fn write_outputs(
    r: &Replay,
    out: &Path,
    cfg: &crate::metrics::MetricsConfig,
) -> Result<(), EvalError> {
    std::fs::create_dir_all(out).map_err(out_err(out))?;
    let secs = |t: i64| r.secs(t);
    let mut csv =
        String::from("t,nav_x,nav_y,nav_value,nav_region,truth_region,object,truth_object");
    for o in &r.objects {
        csv += &format!(",p_{}", o.replace([',', '\n'], "_"));
    }
    csv.push('\n');
    for row in &r.timeline {
        let (x, y, v) = match row.nav {
            Some(([x, y], v)) => (x.to_string(), y.to_string(), v.to_string()),
            None => (String::new(), String::new(), String::new()),
        };
        csv += &format!(
            "{},{x},{y},{v},{},{},{},{}",
            secs(row.t_ns),
            csv_field(row.nav_region.as_deref()),
            csv_field(row.truth_region.as_deref()),
            csv_field(row.object.as_deref()),
            csv_field(row.truth_object.as_deref())
        );
        for k in 0..r.objects.len() {
            match row.p.get(k) {
                Some(p) => csv += &format!(",{p}"),
                None => csv.push(','),
            }
        }
        csv.push('\n');
    }
    let f = out.join("timeline.csv");
    guider_bag::atomic::write(&f, csv).map_err(out_err(&f))?;
    if !r.methods.is_empty() {
        let mut csv = String::from("t");
        for (m, _) in &r.methods {
            csv += &format!(",{m}");
        }
        csv.push('\n');
        for row in &r.timeline {
            csv += &secs(row.t_ns).to_string();
            for p in &row.compare {
                csv += &format!(",{}", csv_field(p.as_deref()));
            }
            csv.push('\n');
        }
        let f = out.join("baselines.csv");
        guider_bag::atomic::write(&f, csv).map_err(out_err(&f))?;
    }

    let rec = &r.recording;
    let ev = |name: &str| rec.event(name).map(secs);
    let at_snapshot = rec.snapshot.as_ref().and_then(|s| {
        r.timeline
            .iter()
            .rfind(|row| row.t_ns <= s.t_ns)
            .and_then(|row| row.nav.map(|(p, v)| (p, v, row.nav_region.clone())))
    });
    let metrics = serde_json::json!({
        "trial": rec.source.display().to_string(),
        "duration_s": (rec.end_ns - rec.start_ns) as f64 * 1e-9,
        "events": {
            "nav_contact": ev("nav_contact"),
            "scan_start": ev("scan_start"),
            "scan_end": ev("scan_end"),
            "grasp_command": ev("grasp_command"),
        },
        "area_at_snapshot": at_snapshot.map(|(p, v, region)| serde_json::json!({"peak": p, "value": v, "region": region})),
        "methods": scores_json(&score(r, cfg), cfg),
        "objects": r.objects,
        "perception_ids": r.names,
        "missed_objects": r.missed,
        "warnings": r.warnings,
    });
    let f = out.join("metrics.json");
    guider_bag::atomic::write(&f, serde_json::to_string_pretty(&metrics).expect("json"))
        .map_err(out_err(&f))?;

    #[cfg(feature = "plot")]
    write_plots(r, out)?;
    Ok(())
}

/// The replay's figures: the belief map at the start, the hand-over and the end; the object
/// probabilities over time.
#[cfg(feature = "plot")]
fn write_plots(r: &Replay, out: &Path) -> Result<(), EvalError> {
    let rec = &r.recording;
    let start = rec.start_ns;
    let secs = |t: i64| (t - start) as f64 * 1e-9;
    // Plots: the belief map at the start, the hand-over and the end; the object probabilities.
    if let Some(map) = &rec.map {
        let g = map.geometry;
        let path: Vec<[f64; 2]> = rec.odom.iter().map(|o| [o.x, o.y]).collect();
        for (name, dense) in &r.beliefs {
            let peak = dense
                .iter()
                .enumerate()
                .fold(None::<(usize, f32)>, |b, (i, &v)| match b {
                    Some((_, bv)) if bv >= v => b,
                    _ => Some((i, v)),
                })
                .map(|(i, _)| g.centre(i));
            let png = out.join(format!("belief_{name}.png"));
            crate::plot::belief_png(
                &png,
                dense,
                &g,
                &path,
                peak,
                &format!("Synergy Map ({name})"),
            )
            .map_err(|e| EvalError::Output(png.clone(), e.to_string()))?;
        }
    }
    if !r.objects.is_empty() {
        let rows: Vec<&TimelineRow> = r.timeline.iter().filter(|row| !row.p.is_empty()).collect();
        let t: Vec<f64> = rows.iter().map(|row| secs(row.t_ns)).collect();
        let series: Vec<Vec<f64>> = (0..r.objects.len())
            .map(|k| rows.iter().map(|row| row.p[k]).collect())
            .collect();
        let events: Vec<(f64, String)> = rec
            .events
            .iter()
            .filter(|(te, v)| {
                let named = v["event"] == "cue"
                    || v["event"] == "grasp_command"
                    || v["event"] == "scan_end";
                named && t.first().is_some_and(|&t0| secs(*te) >= t0)
            })
            .map(|(t, v)| (secs(*t), v["event"].as_str().unwrap_or("?").to_string()))
            .collect();
        let png = out.join("probabilities.png");
        crate::plot::probs_png(
            &png,
            &t,
            &r.objects,
            &series,
            &events,
            "Object probabilities",
        )
        .map_err(|e| EvalError::Output(png.clone(), e.to_string()))?;
    }
    Ok(())
}

/// `guider replay`: the text to print on success.
pub fn replay_command(
    source: &ConfigSource,
    trial: &Path,
    config: Option<&Path>,
    out: &Path,
) -> Result<String, EvalError> {
    replay_command_with(source, trial, config, out, None)
}

/// `guider replay [--mcap]`: [`replay_command`], with `mcap` also writing `DIR/intent.mcap`
/// ([`crate::intent_mcap`]).
pub fn replay_command_with(
    source: &ConfigSource,
    trial: &Path,
    config: Option<&Path>,
    out: &Path,
    mcap: Option<crate::intent_mcap::IntentMcapOptions>,
) -> Result<String, EvalError> {
    let plan = source.load(config)?;
    let cfg = crate::metrics::MetricsConfig::from_plan(&plan)?;
    let rec = read_trial(trial, &plan)?;
    let r = match mcap {
        None => replay_plan(&rec, plan, trial)?,
        Some(options) => {
            let frame = InputSettings::from_plan(&plan)?.map_frame;
            let labelled = rec
                .labels
                .iter()
                .any(|(_, v)| v.get("kind").and_then(|k| k.as_str()) == Some("intent"));
            let mut writer =
                crate::intent_mcap::IntentMcap::create(out, &frame, labelled, options)?;
            let replayed =
                replay_plan_observed(&rec, plan, trial, guider_core::Feed::Batch, &mut |view| {
                    writer.tick(view)
                });
            match replayed {
                Ok(r) => {
                    writer.finish()?;
                    r
                }
                Err(e) => {
                    writer.discard();
                    return Err(e);
                }
            }
        }
    };
    write_outputs(&r, out, &cfg)?;
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    // A phase that cannot be scored is the user's to see, not a silent `"error"` in the JSON.
    if let Some(u) = crate::evaluate::unscored(trial, &score(&r, &cfg)).first() {
        return Err(EvalError::Usage(format!(
            "{}: cannot score {}; the timeline and metrics.json are in {}",
            trial.display(),
            u.split_once(": ").map_or(u.as_str(), |(_, why)| why),
            out.display()
        )));
    }
    Ok(format!(
        "{} ticks, {} objects ({} missed); outputs in {}\n",
        r.timeline.len(),
        r.objects.len(),
        r.missed.len(),
        out.display()
    ))
}
