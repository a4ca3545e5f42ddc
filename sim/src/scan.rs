//! Sensing at arrival (paper §"Scene Acquisition"): the autonomous six-view scan of the
//! workspace over ≈ 35 s and the first RGB frame with its raw depth, rendered by the ray-casting
//! renderer (`guider_render`) with D435i-like intrinsics and the world's `[scan.noise]` (by default
//! `DepthNoise::realsense()`: axial noise, random drop-outs, the stereo shadow, holes and flying
//! pixels at depth edges), plus glare, shadow and spurious-depth artefacts ([`crate::artefacts`]).
//!
//! Camera model: the base stands still at its rest pose; the wrist camera is carried by the arm to
//! each viewpoint of the world's `[scan] views` (eye and target in base_link, image up towards
//! +z). View i of n is taken at scan_start + D (i + ½) / n; scan_end = scan_start + D. View 0 is
//! the snapshot: its colour image and raw depth go to perception, and the ground-truth centroids
//! come from its noise-free render ([`guider_render::visible_centroids`]).
//!
//! The views are rendered in parallel (rayon), each with its own noise seed and artefact stream,
//! and collected in view order, so the result does not depend on the number of threads.

use guider_core::vision::{Intrinsics, Pose};
use guider_render::{d435i_640x480, look_at, render, visible_centroids, Camera, ObjectKind, Scene};
use rayon::prelude::*;

use crate::artefacts::apply;
use crate::config::{ns, SimConfig};
use crate::error::SimError;
use crate::pose2::Pose2;
use crate::seed::{Draw, TrialSeed};
use crate::trial::View;
use crate::world::World;

/// What the scan produced.
#[derive(Debug, Clone)]
pub struct ScanOutcome {
    /// The views in capture order.
    pub views: Vec<View>,
    /// The snapshot (view 0 with its colour image).
    pub snapshot: View,
    /// The snapshot's labels (0 nothing, i + 1 = scene object i).
    pub snapshot_labels: Vec<u16>,
    /// Noise-free visible centroids per scene object (map frame).
    pub centroids: Vec<Option<[f64; 3]>>,
    /// base_link → snapshot camera.
    pub camera_mount: Pose,
}

/// The camera intrinsics at the configured downscale (640 × 480 D435i divided by `k`).
pub fn intrinsics(cfg: &SimConfig) -> Intrinsics {
    let k = d435i_640x480();
    let d = cfg.image_downscale.max(1);
    let f = d as f64;
    Intrinsics {
        width: k.width / d,
        height: k.height / d,
        fx: k.fx / f,
        fy: k.fy / f,
        cx: k.cx / f,
        cy: k.cy / f,
    }
}

/// The camera poses (in base_link) of the world's scan views.
pub fn view_poses(world: &World) -> Result<Vec<Pose>, SimError> {
    world
        .spec()
        .scan
        .views
        .iter()
        .map(|v| look_at(v.eye, v.target, [0.0, 0.0, 1.0]).map_err(SimError::from))
        .collect()
}

enum Job {
    View(usize),
    Centroids,
}

enum Done {
    View(Box<View>, Vec<u16>),
    Centroids(Vec<Option<[f64; 3]>>),
}

/// Renders the scan of region `region` with the base at `rest`, starting at `start_ns`.
pub fn scan(
    world: &World,
    region: usize,
    rest: Pose2,
    start_ns: i64,
    cfg: &SimConfig,
    seed: &TrialSeed,
) -> Result<ScanOutcome, SimError> {
    let spec = &world.spec().scan;
    let scene: &Scene = world.scene(region);
    let k = intrinsics(cfg);
    let in_base = view_poses(world)?;
    let base = rest.to_pose();
    let n = in_base.len();
    let table_label = scene
        .objects
        .iter()
        .position(|o| o.kind == ObjectKind::Table)
        .map_or(0, |i| i as u16 + 1);
    let mut jobs: Vec<Job> = (0..n).map(Job::View).collect();
    jobs.push(Job::Centroids);
    let done: Vec<Result<Done, SimError>> = jobs
        .par_iter()
        .map(|job| match *job {
            Job::View(i) => {
                let camera = Camera {
                    intrinsics: k,
                    pose: base * in_base[i],
                };
                let noise_seed = seed.sub_indexed("scan.noise", i as u64);
                let mut r = render(scene, &camera, &spec.noise, noise_seed)?;
                let mut draw = Draw::new(seed.sub_indexed("scan.artefacts", i as u64));
                let artefacts = apply(
                    &spec.artefacts,
                    &mut r.rgb,
                    &mut r.depth,
                    &r.labels,
                    table_label,
                    &mut draw,
                );
                let t_ns = start_ns + ns(spec.duration * (i as f64 + 0.5) / n as f64);
                let keep_rgb = i == 0 || spec.rgb_all_views;
                let view = View {
                    t_ns,
                    camera_in_map: camera.pose,
                    camera_in_base: in_base[i],
                    intrinsics: k,
                    rgb: keep_rgb.then_some(r.rgb),
                    depth: r.depth,
                    artefacts,
                };
                let labels = if i == 0 { r.labels } else { Vec::new() };
                Ok(Done::View(Box::new(view), labels))
            }
            Job::Centroids => {
                let camera = Camera {
                    intrinsics: k,
                    pose: base * in_base[0],
                };
                Ok(Done::Centroids(visible_centroids(scene, &camera)?))
            }
        })
        .collect();
    let mut views = Vec::with_capacity(n);
    let mut labels = Vec::new();
    let mut centroids = Vec::new();
    for d in done {
        match d? {
            Done::View(v, l) => {
                if views.is_empty() {
                    labels = l;
                }
                views.push(*v);
            }
            Done::Centroids(c) => centroids = c,
        }
    }
    let mut snapshot = views[0].clone();
    if !spec.rgb_all_views {
        // The scan's copy of view 0 keeps depth only, like the other views.
        views[0].rgb = None;
    }
    snapshot.t_ns = views[0].t_ns;
    Ok(ScanOutcome {
        views,
        snapshot,
        snapshot_labels: labels,
        centroids,
        camera_mount: in_base[0],
    })
}
