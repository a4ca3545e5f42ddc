//! `guider perceive`: one RGB-D snapshot through the perception stages of the config to a ranked,
//! feasibility-checked object list, with every intermediate map written out.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use guider_core::perception::{Detections, PointCloud, Snapshot};
use guider_core::vision::{FloatMap, Pose};
use guider_core::{Output, Pipeline, PortKind, Streams};

use crate::commands::{input_err as input, load_plan, out_err, CliError};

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

/// `guider perceive --rgb RGB.png --depth DEPTH.png --camera CAM.yaml [--pose POSE.json]
/// [--config C] --out DIR`.
pub fn perceive(
    rgb: &Path,
    depth: &Path,
    camera: &Path,
    pose: Option<&Path>,
    config: Option<&Path>,
    out: &Path,
) -> Result<PerceiveSummary, CliError> {
    let mut plan = load_plan(config)?;
    let det = plan.detections.ok_or_else(|| {
        CliError::Usage(format!(
            "{}: key `readout.detections`: missing; `guider perceive` needs the stage whose object list is perception's answer",
            plan.source.display()
        ))
    })?;
    plan.retain_upstream_of(&[det]);
    let det = plan.detections.expect("kept");
    let rgb_img = crate::io_vision::load_rgb_png(rgb)?;
    let depth_img = crate::io_vision::load_depth_png(depth)?;
    let intrinsics = crate::io_vision::load_camera_info(camera)?;
    let frame = if pose.is_some() { "base" } else { "camera" };
    let pose = match pose {
        Some(p) => crate::io_vision::load_pose_json(p)?,
        None => Pose::identity(),
    };
    if (rgb_img.width, rgb_img.height) != (depth_img.width, depth_img.height) {
        return Err(input(
            depth,
            format!(
                "depth image is {}×{} but the RGB image {} is {}×{}; expected the same size",
                depth_img.width,
                depth_img.height,
                rgb.display(),
                rgb_img.width,
                rgb_img.height
            ),
        ));
    }
    if (intrinsics.width, intrinsics.height) != (depth_img.width, depth_img.height) {
        return Err(input(
            camera,
            format!(
                "camera is {}×{} but the images are {}×{}; expected image_width/image_height to match",
                intrinsics.width, intrinsics.height, depth_img.width, depth_img.height
            ),
        ));
    }
    if depth_img.mm.iter().all(|&d| d == 0) {
        return Err(input(
            depth,
            "every pixel is 0 (no depth reading); expected a 16-bit depth image in millimetres",
        ));
    }
    let snap = Arc::new(Snapshot {
        t_ns: 0,
        rgb: rgb_img,
        depth: depth_img,
        intrinsics,
        pose,
    });
    let pipeline = run_snapshot(plan, snap.clone())?;
    let stage_times = pipeline.stage_times();

    std::fs::create_dir_all(out.join("stages")).map_err(out_err(out))?;
    let plan = pipeline.plan();
    let mut warnings: Vec<String> = Vec::new();
    let mut detections = Detections::default();
    let mut stage_maps: Vec<(String, FloatMap)> = Vec::new();
    let mut clusters: Option<PointCloud> = None;
    for i in 0..plan.stages.len() {
        let h = pipeline.handle(i);
        match h.output() {
            Output::Cloud(c) => {
                warnings.extend(
                    c.warnings
                        .iter()
                        .map(|w| format!("stage `{}`: {w}", plan.stages[i].name)),
                );
                if let Some(p) = c.plane {
                    let f = out.join("plane.json");
                    let v =
                        serde_json::json!({"normal": p.normal, "offset": p.offset, "frame": frame});
                    std::fs::write(&f, serde_json::to_string_pretty(&v).expect("json"))
                        .map_err(out_err(&f))?;
                }
                if !c.labels.is_empty() || (!c.centroids.is_empty() && clusters.is_none()) {
                    clusters = Some(c.clone());
                }
            }
            Output::Saliency(s) => stage_maps.push(("saliency".into(), s.s.clone())),
            Output::Instances(ins) => {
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
                let f = out.join("prompts.png");
                crate::plot::prompts_png(&f, &snap.rgb, &ins.prompts)
                    .map_err(|e| CliError::Output(f.clone(), e.to_string()))?;
            }
            Output::Pixels(p) => {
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
    for (name, map) in &stage_maps {
        let npy = out.join("stages").join(format!("{name}.npy"));
        crate::npy::write_f32_2d(&npy, map.height as usize, map.width as usize, &map.data)
            .map_err(out_err(&npy))?;
        let png = out.join("stages").join(format!("{name}.png"));
        crate::plot::image_map_png(&png, map, name)
            .map_err(|e| CliError::Output(png.clone(), e.to_string()))?;
    }
    if let Some(c) = &clusters {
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
        crate::ply::write_ply(&f, &c.points, Some(&colours), Some(&labels)).map_err(out_err(&f))?;
    }
    let objs: Vec<serde_json::Value> = detections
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
        .collect();
    let f = out.join("objects.json");
    std::fs::write(&f, serde_json::to_string_pretty(&objs).expect("json")).map_err(out_err(&f))?;
    if detections.objects.is_empty() {
        warnings.push("no object found".into());
    }
    Ok(PerceiveSummary {
        detections,
        warnings,
        stage_times,
    })
}

/// Runs the perception stages of `plan` on one snapshot, with per-stage profiling on; writes
/// nothing. The stage outputs are read from the returned pipeline's handles.
pub fn run_snapshot(plan: guider_core::Plan, snap: Arc<Snapshot>) -> Result<Pipeline, CliError> {
    let streams = Streams::new(Vec::new(), Vec::new())
        .and_then(|s| s.with_snapshots(vec![snap]))
        .map_err(CliError::Run)?;
    let mut pipeline = Pipeline::new(plan);
    pipeline.set_profiling(true);
    pipeline
        .setup(None, None)
        .map_err(|e| CliError::Run(e.to_string()))?;
    pipeline.run(&streams, |_, _| Ok::<(), CliError>(()))?;
    Ok(pipeline)
}

/// Where `perceive` writes a stage map.
pub fn stage_path(out: &Path, name: &str) -> PathBuf {
    out.join("stages").join(format!("{name}.npy"))
}
