//! `guider perceive`: one RGB-D snapshot through the perception stages of the config to a ranked,
//! feasibility-checked object list, with every intermediate map written out.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use guider_core::perception::{Detections, PlaneInfo, PointCloud, Snapshot};
use guider_core::vision::{FloatMap, Pose};
use guider_core::{Output, Pipeline, Plan, PortKind, Streams};

use guider_bag::formats::{npy, ply, vision};

use crate::error::{input_err as input, out_err};
use crate::{ConfigSource, EvalError};

/// What `guider perceive` produced.
#[derive(Debug, Clone)]
pub struct PerceiveSummary {
    /// The objects.
    pub detections: Detections,
    /// Warnings worth a line on stderr.
    pub warnings: Vec<String>,
    /// Wall time of each perception stage (for `--timings`; not part of any output file).
    pub stage_times: Vec<guider_core::StageTime>,
}

/// What `guider perceive` writes besides `objects.json` and `plane.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PerceiveOutputs {
    /// The stage maps as `stages/<name>.npy` (float32, one value per pixel).
    pub stage_npy: bool,
    /// The stage maps as `stages/<name>.png`, the prompts over the RGB image (`prompts.png`) and
    /// the labelled cloud (`clusters.ply`).
    pub stage_images: bool,
}

impl PerceiveOutputs {
    /// Every file (the default of `guider perceive`).
    pub const ALL: Self = Self {
        stage_npy: true,
        stage_images: true,
    };
    /// `objects.json` and `plane.json` only (`guider perceive --no-stages`).
    pub const OBJECTS_ONLY: Self = Self {
        stage_npy: false,
        stage_images: false,
    };
}

/// `guider perceive --rgb RGB.png --depth DEPTH.png --camera CAM.yaml [--pose POSE.json]
/// [--config C] --out DIR`: [`perceive_with`] writing every file ([`PerceiveOutputs::ALL`]).
pub fn perceive(
    source: &ConfigSource,
    rgb: &Path,
    depth: &Path,
    camera: &Path,
    pose: Option<&Path>,
    config: Option<&Path>,
    out: &Path,
) -> Result<PerceiveSummary, EvalError> {
    perceive_with(
        source,
        rgb,
        depth,
        camera,
        pose,
        config,
        out,
        PerceiveOutputs::ALL,
    )
}

/// [`perceive`], writing the files `outputs` selects besides `objects.json` and `plane.json`
/// (the detections do not depend on it: only what is written does).
// One argument per `guider perceive` flag (the CLI and the Python binding call it as such).
#[allow(clippy::too_many_arguments)]
pub fn perceive_with(
    source: &ConfigSource,
    rgb: &Path,
    depth: &Path,
    camera: &Path,
    pose: Option<&Path>,
    config: Option<&Path>,
    out: &Path,
    outputs: PerceiveOutputs,
) -> Result<PerceiveSummary, EvalError> {
    let plan = perception_plan(source.load(config)?)?;
    let rgb_img = vision::load_rgb_png(rgb)?;
    let depth_img = vision::load_depth_png(depth)?;
    let intrinsics = vision::load_camera_info(camera)?;
    let frame = if pose.is_some() { "base" } else { "camera" };
    let pose = match pose {
        Some(p) => vision::load_pose_json(p)?,
        None => Pose::identity(),
    };
    let snap = Arc::new(Snapshot {
        t_ns: 0,
        rgb: rgb_img,
        depth: depth_img,
        intrinsics,
        pose,
    });
    check_snapshot(&snap, &SnapshotSources { rgb, depth, camera })?;
    let p = perceive_snapshot(plan, snap.clone(), outputs)?;

    let stages = outputs.stage_npy || outputs.stage_images;
    let dir = if stages {
        out.join("stages")
    } else {
        out.to_path_buf()
    };
    std::fs::create_dir_all(&dir).map_err(out_err(&dir))?;
    if let Some(pl) = p.plane {
        let f = out.join("plane.json");
        let v = serde_json::json!({"normal": pl.normal, "offset": pl.offset, "frame": frame});
        guider_bag::atomic::write(&f, serde_json::to_string_pretty(&v).expect("json"))
            .map_err(out_err(&f))?;
    }
    if let Some(prompts) = &p.prompts {
        let f = out.join("prompts.png");
        crate::plot::prompts_png(&f, &snap.rgb, prompts)
            .map_err(|e| EvalError::Output(f.clone(), e.to_string()))?;
    }
    for (name, map) in &p.stage_maps {
        if outputs.stage_npy {
            let npy = dir.join(format!("{name}.npy"));
            npy::write_f32_2d(&npy, map.height as usize, map.width as usize, &map.data)
                .map_err(out_err(&npy))?;
        }
        if outputs.stage_images {
            let png = dir.join(format!("{name}.png"));
            crate::plot::image_map_png(&png, map, name)
                .map_err(|e| EvalError::Output(png.clone(), e.to_string()))?;
        }
    }
    if let Some(c) = &p.clusters {
        let f = out.join("clusters.ply");
        let labels: Vec<i32> = if c.labels.len() == c.points.len() {
            c.labels.clone()
        } else {
            vec![-1; c.points.len()]
        };
        let colours: Vec<[u8; 3]> = labels
            .iter()
            .map(|&l| crate::plot::label_colour(l))
            .collect();
        ply::write_ply(&f, &c.points, Some(&colours), Some(&labels)).map_err(out_err(&f))?;
    }
    let objs = objects_json(&p.detections);
    let f = out.join("objects.json");
    guider_bag::atomic::write(&f, serde_json::to_string_pretty(&objs).expect("json"))
        .map_err(out_err(&f))?;
    let mut warnings = vision::camera_info_warnings(camera);
    warnings.extend(p.warnings);
    if p.detections.objects.is_empty() {
        warnings.push("no object found".into());
    }
    Ok(PerceiveSummary {
        detections: p.detections,
        warnings,
        stage_times: p.stage_times,
    })
}

/// A config's perception: the plan cut to the `[readout] detections` stage and what it reads;
/// an error when the config names no such stage. Cutting an already cut plan changes nothing.
pub fn perception_plan(mut plan: Plan) -> Result<Plan, EvalError> {
    let det = plan.detections.ok_or_else(|| {
        EvalError::Usage(format!(
            "{}: key `readout.detections`: missing; `guider perceive` needs the stage whose object list is perception's answer",
            plan.source.display()
        ))
    })?;
    plan.retain_upstream_of(&[det]);
    Ok(plan)
}

/// Where the parts of a snapshot came from, to name them in [`check_snapshot`]'s messages:
/// the files of `guider perceive`, or whatever names a program gives its in-memory images.
#[derive(Debug, Clone, Copy)]
pub struct SnapshotSources<'a> {
    /// The RGB image.
    pub rgb: &'a Path,
    /// The depth image.
    pub depth: &'a Path,
    /// The camera info.
    pub camera: &'a Path,
}

/// The checks `guider perceive` makes on a snapshot before perceiving it: the RGB and the depth
/// image of one size, the camera's size theirs, and at least one depth reading.
pub fn check_snapshot(snap: &Snapshot, src: &SnapshotSources<'_>) -> Result<(), EvalError> {
    let (rgb_img, depth_img, intrinsics) = (&snap.rgb, &snap.depth, &snap.intrinsics);
    if (rgb_img.width, rgb_img.height) != (depth_img.width, depth_img.height) {
        return Err(input(
            src.depth,
            format!(
                "depth image is {}×{} but the RGB image {} is {}×{}; expected the same size",
                depth_img.width,
                depth_img.height,
                src.rgb.display(),
                rgb_img.width,
                rgb_img.height
            ),
        ));
    }
    if (intrinsics.width, intrinsics.height) != (depth_img.width, depth_img.height) {
        return Err(input(
            src.camera,
            format!(
                "camera is {}×{} but the images are {}×{}; expected image_width/image_height to match",
                intrinsics.width, intrinsics.height, depth_img.width, depth_img.height
            ),
        ));
    }
    if depth_img.mm.iter().all(|&d| d == 0) {
        return Err(input(
            src.depth,
            "every pixel is 0 (no depth reading); expected a 16-bit depth image in millimetres",
        ));
    }
    Ok(())
}

/// What perception made of one snapshot, in memory (see [`perceive_snapshot`]).
#[derive(Debug, Clone)]
pub struct Perceived {
    /// The objects: the `[readout] detections` stage's list.
    pub detections: Detections,
    /// Warnings worth a line on stderr: the point-cloud stages', then the object list's.
    pub warnings: Vec<String>,
    /// Wall time of each perception stage.
    pub stage_times: Vec<guider_core::StageTime>,
    /// The table plane a point-cloud stage found (the last one that found one).
    pub plane: Option<PlaneInfo>,
    /// The stage maps (one value per pixel) by name, in execution order, then `final` (every
    /// object's pixels at its score g_i); empty unless [`PerceiveOutputs`] asks for a file of
    /// them.
    pub stage_maps: Vec<(String, FloatMap)>,
    /// The instance stage's prompts (pixel coordinates), with `stage_images`.
    pub prompts: Option<Vec<[f64; 2]>>,
    /// The labelled point cloud, with `stage_images`.
    pub clusters: Option<PointCloud>,
}

/// Runs a config's perception (`plan`, cut with [`perception_plan`] here) on one snapshot and
/// collects what `outputs` says `guider perceive` writes; writes nothing.
pub fn perceive_snapshot(
    plan: Plan,
    snap: Arc<Snapshot>,
    outputs: PerceiveOutputs,
) -> Result<Perceived, EvalError> {
    let plan = perception_plan(plan)?;
    let det = plan.detections.expect("kept");
    let pipeline = run_snapshot(plan, snap.clone())?;
    let stage_times = pipeline.stage_times();

    let stages = outputs.stage_npy || outputs.stage_images;
    let plan = pipeline.plan();
    let mut warnings: Vec<String> = Vec::new();
    let mut detections = Detections::default();
    let mut stage_maps: Vec<(String, FloatMap)> = Vec::new();
    let mut clusters: Option<PointCloud> = None;
    let mut plane = None;
    let mut prompts = None;
    for i in 0..plan.stages.len() {
        let h = pipeline.handle(i);
        match h.output() {
            Output::Cloud(c) => {
                warnings.extend(
                    c.warnings
                        .iter()
                        .map(|w| format!("stage `{}`: {w}", plan.stages[i].name)),
                );
                if c.plane.is_some() {
                    plane = c.plane;
                }
                if outputs.stage_images
                    && (!c.labels.is_empty() || (!c.centroids.is_empty() && clusters.is_none()))
                {
                    clusters = Some(c.clone());
                }
            }
            Output::Saliency(s) if stages => stage_maps.push(("saliency".into(), s.s.clone())),
            Output::Instances(ins) if stages => {
                let m = &ins.merged;
                let data = m.data.iter().map(|&b| if b { 1.0 } else { 0.0 }).collect();
                stage_maps.push((
                    "instances".into(),
                    FloatMap {
                        width: m.width,
                        height: m.height,
                        data,
                    },
                ));
                if outputs.stage_images {
                    prompts = Some(ins.prompts.clone());
                }
            }
            Output::Pixels(p) if stages => {
                if p.stages.is_empty() {
                    stage_maps.push(("fused".into(), p.p.clone()));
                } else {
                    stage_maps.extend(p.stages.iter().cloned());
                }
            }
            Output::Detections(d) if i == det => detections = d.clone(),
            _ => {}
        }
    }
    warnings.extend(detections.warnings.iter().cloned());
    if !plan.stages.iter().any(|s| s.spec.output == PortKind::Cloud) {
        warnings.push("the config has no point-cloud stage".into());
    }
    if stages {
        // final: every object's pixels at its score g_i
        let (w, h) = (snap.intrinsics.width, snap.intrinsics.height);
        let mut g = FloatMap::filled(w, h, 0.0);
        for o in &detections.objects {
            for (px, &m) in g.data.iter_mut().zip(&o.mask.data) {
                if m {
                    *px = o.g as f32;
                }
            }
        }
        stage_maps.push(("final".into(), g));
    }
    Ok(Perceived {
        detections,
        warnings,
        stage_times,
        plane,
        stage_maps,
        prompts,
        clusters,
    })
}

/// The objects as `objects.json` lists them: `id`, `pixels`, `bbox`, `centroid`, `p0` (= g_i),
/// `feasible` and `not_judged`, in pooled order.
pub fn objects_json(detections: &Detections) -> Vec<serde_json::Value> {
    detections
        .objects
        .iter()
        .map(|o| {
            serde_json::json!({
                "id": o.id,
                "pixels": o.pixels,
                "bbox": o.bbox,
                "centroid": o.centroid,
                "p0": o.g,
                "feasible": o.feasible,
                "not_judged": o.not_judged,
            })
        })
        .collect()
}

/// Runs the perception stages of `plan` on one snapshot, with per-stage profiling on; writes
/// nothing. The stage outputs are read from the returned pipeline's handles.
pub fn run_snapshot(plan: guider_core::Plan, snap: Arc<Snapshot>) -> Result<Pipeline, EvalError> {
    let streams = Streams::new(Vec::new(), Vec::new())
        .and_then(|s| s.with_snapshots(vec![snap]))
        .map_err(EvalError::Run)?;
    let mut pipeline = Pipeline::new(plan);
    pipeline.set_profiling(true);
    pipeline
        .setup(None, None)
        .map_err(|e| EvalError::Run(e.to_string()))?;
    pipeline.run(&streams, |_, _| Ok::<(), EvalError>(()))?;
    Ok(pipeline)
}

/// Where `perceive` writes a stage map.
pub fn stage_path(out: &Path, name: &str) -> PathBuf {
    out.join("stages").join(format!("{name}.npy"))
}
