//! `guider perception-bench`: the perception benchmark of issue 13 (point 2). Renders random
//! tabletop scenes ([`guider_render::random_scene`], objects from [`guider_render::catalogue`]),
//! runs `guider perceive` on each and scores the object list against the renderer's truth.
//!
//! ```text
//! guider perception-bench --scenes N --seed S --out DIR [--config C]
//! guider perception-bench --from DIR [--config C] --out DIR2
//! ```
//!
//! The first form writes N scenes to `DIR/scenes/` (scene i from seed
//! `guider_render::random_scene::scene_seed(S, i)`) and scores them into `DIR`; the second scores
//! the scenes of any folder in the same layout (for example real frames a user labelled) into
//! `DIR2`.
//!
//! # Layout
//! ```text
//! DIR/scenes/<scene_id>/        scene ids s0000, s0001, … (any names with --from, sorted)
//!     rgb.png                   8-bit RGB
//!     depth.png                 16-bit depth, mm, 0 = no reading (the sensor model's faults in it)
//!     camera.yaml               ROS camera_info (D435i-like 640 × 480)
//!     pose.json                 camera optical frame in the world (base) frame (optional with --from)
//!     labels.png                16-bit instance labels: 0 nothing, 1 the table, k the object of label k
//!     truth.json                {"seed", "bench_seed", "index", "noise_seed", "table_label",
//!                                "table_height", "near_pairs": [[label, label]],
//!                                "objects": [{"label", "name", "class", "dims", "position", "yaw",
//!                                "height", "colour", "truth": {"footprint_short_side",
//!                                "inscribed_radius", "graspable_width"}, "surface_centroid",
//!                                "visible_centroid",
//!                                "visible_pixels", "median_true_depth"}]}
//!                               (with --from only "objects[].label" is required)
//!     out/                      what `guider perceive --no-stages` wrote (objects.json,
//!                               plane.json); with `--stage-images` also prompts.png,
//!                               clusters.ply and stages/*.png (never the stages' .npy maps)
//! DIR/scenes.csv                one row per scene
//! DIR/objects.csv               one row per true object, then one per spurious detection
//! DIR/timings.csv               per scene, the whole `perceive` call and every stage (ms)
//! DIR/summary.md                totals, per-check accuracy against both truths, the scene-set
//!                               hash; stage time medians in its last section
//! DIR/summary.png               per-scene found share and check accuracies
//! ```
//! Every file except `timings.csv` and the timing section of `summary.md` is byte-identical on a
//! rerun.
//!
//! # Scores (see [`score`])
//! Per true object: found (a one-to-one greedy match with mask IoU ≥ 0.5), split (≥ 2 detections
//! each covering ≥ 20 % of it), mask IoU, centroid error (m, detection centroid vs. the
//! area-weighted mean of the visible surface, [`guider_render::surface_centroids`], the quantity
//! the paper's voxel-sampled cluster centroid estimates; the per-pixel mean
//! [`guider_render::visible_centroids`] is a second column); per detection: spurious
//! (unmatched and < 20 % of every true object). Each feasibility check's verdict (`true`,
//! `false` or `null` in `objects.json`) on every found object is compared with two truths:
//! 1. **physical**: the catalogue's analytic value against the tool's threshold (`bbox`: short
//!    side ≤ 2r, `morph`: inscribed radius < r, `adv`: graspable width ≤ 2r); objects within
//!    12 % of the threshold, |v − θ| ≤ 0.12 θ, and classes without a value are not judged;
//! 2. **exact**: the same check, built from the config's stage table and tool, run through
//!    [`guider_tool::tool::FeasibilityCheck`] on the exact noise-free label mask with the exact
//!    scale γ = median true depth / f_x (`median_true_depth` from a noise-free render; for a
//!    folder without it, the median measured depth over the label mask). This measures
//!    robustness to sensor noise and segmentation only.
//!
//! A `null` verdict on a judged object counts as not right. The scene-set hash is FNV-1a (64 bit)
//! over every scene's id and input files (the six files above, in that order, each as name,
//! length, bytes).

pub mod score;

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use guider_core::vision::{DepthImage, Intrinsics, Mask};
use guider_core::Plan;
use guider_cues::feasibility::adv::{AdvConfig, AdvFeasibility};
use guider_cues::feasibility::bbox::{BboxConfig, BboxFeasibility};
use guider_cues::feasibility::morph::{MorphConfig, MorphFeasibility};
use guider_render::random_scene::{generate, scene_seed, GeneratedScene, SceneGenConfig};
use guider_render::{render, surface_centroids, visible_centroids, DepthNoise, PhysicalTruth};
use guider_tool::stage::take_tool;
use guider_tool::tool::{metric_scale, FeasibilityCheck, ObjectView, Tool};
use serde::{Deserialize, Serialize};

use crate::error::{input_err, out_err};
use crate::{ConfigSource, EvalError};
use score::{judged, match_greedy, Agreement, Overlaps};

/// Least IoU of a match.
pub const MIN_IOU: f64 = 0.5;
/// Least share of a true object a detection must cover to count towards a split.
pub const SPLIT_COVER: f64 = 0.2;
/// Relative band around a threshold in which the physical truth is not judged.
pub const BAND: f64 = 0.12;
/// The checks with a physical truth, in report order.
pub const CHECKS: [&str; 3] = ["bbox", "morph", "adv"];
/// The input files of a scene, in hashing order.
pub const SCENE_FILES: [&str; 6] = [
    "rgb.png",
    "depth.png",
    "camera.yaml",
    "pose.json",
    "truth.json",
    "labels.png",
];

/// Where the scenes come from.
#[derive(Debug, Clone, Copy)]
pub enum Source<'a> {
    /// Render `scenes` scenes from benchmark seed `seed` into the output folder.
    Generate {
        /// Number of scenes.
        scenes: u32,
        /// Benchmark seed.
        seed: u64,
    },
    /// Score the scenes of this folder.
    From(&'a Path),
}

/// Arguments of `guider perception-bench`.
#[derive(Debug, Clone, Copy)]
pub struct BenchArgs<'a> {
    /// The scenes.
    pub source: Source<'a>,
    /// Pipeline config (default: the built-in one).
    pub config: Option<&'a Path>,
    /// Output folder.
    pub out: &'a Path,
    /// Also write each scene's stage images (`out/stages/*.png`, `prompts.png`, `clusters.ply`);
    /// the timings then include writing them.
    pub stage_images: bool,
    /// Show a progress bar.
    pub progress: bool,
}

/// The truth file of a scene (`truth.json`); only `objects[].label` is required when reading.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthFile {
    /// The scene's generator seed.
    #[serde(default)]
    pub seed: Option<u64>,
    /// The benchmark seed.
    #[serde(default)]
    pub bench_seed: Option<u64>,
    /// The scene's index in the benchmark.
    #[serde(default)]
    pub index: Option<u64>,
    /// The depth noise seed.
    #[serde(default)]
    pub noise_seed: Option<u64>,
    /// The table's label.
    #[serde(default)]
    pub table_label: Option<u16>,
    /// The table top's height (m).
    #[serde(default)]
    pub table_height: Option<f64>,
    /// Pairs placed 1–2 cm apart by design (labels).
    #[serde(default)]
    pub near_pairs: Vec<[u16; 2]>,
    /// The objects.
    pub objects: Vec<TruthObject>,
}

/// One object of `truth.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruthObject {
    /// Its label in `labels.png`.
    pub label: u16,
    /// Name.
    #[serde(default)]
    pub name: Option<String>,
    /// Catalogue class.
    #[serde(default)]
    pub class: Option<String>,
    /// Dimensions (m).
    #[serde(default)]
    pub dims: BTreeMap<String, f64>,
    /// Frame origin in the world (m).
    #[serde(default)]
    pub position: Option<[f64; 3]>,
    /// Yaw (rad).
    #[serde(default)]
    pub yaw: Option<f64>,
    /// Height (m).
    #[serde(default)]
    pub height: Option<f64>,
    /// Colour.
    #[serde(default)]
    pub colour: Option<[u8; 3]>,
    /// Physical truth per check.
    #[serde(default)]
    pub truth: Option<PhysicalTruth>,
    /// Area-weighted mean of the visible surface (world frame, m): the centroid truth.
    #[serde(default)]
    pub surface_centroid: Option<[f64; 3]>,
    /// Per-pixel mean of the visible surface points (world frame, m).
    #[serde(default)]
    pub visible_centroid: Option<[f64; 3]>,
    /// Visible pixels.
    #[serde(default)]
    pub visible_pixels: Option<usize>,
    /// Median noise-free depth over its pixels (m).
    #[serde(default)]
    pub median_true_depth: Option<f64>,
}

/// A check's verdict in `objects.json`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// No detection, or the check is not in `objects.json`.
    Absent,
    /// `null`: the check did not judge.
    Null,
    /// `true` / `false`.
    Is(bool),
}

impl Verdict {
    fn as_option(self) -> Option<bool> {
        match self {
            Verdict::Is(b) => Some(b),
            _ => None,
        }
    }
    fn name(self) -> &'static str {
        match self {
            Verdict::Absent => "",
            Verdict::Null => "null",
            Verdict::Is(true) => "true",
            Verdict::Is(false) => "false",
        }
    }
}

/// One check on one true object.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckScore {
    /// The verdict of the perception chain.
    pub verdict: Verdict,
    /// The physical value (m).
    pub value: Option<f64>,
    /// The physical truth, `None` when not judged (no value, or in the band).
    pub physical: Option<bool>,
    /// The check on the exact mask (`None`: it could not run).
    pub exact: Option<bool>,
    /// Verdict vs physical truth (`None` for a missed object).
    pub vs_physical: Option<Agreement>,
    /// Verdict vs exact-mask truth (`None` for a missed object).
    pub vs_exact: Option<Agreement>,
}

/// One true object's row.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectScore {
    /// Its truth.
    pub truth: TruthObject,
    /// Visible pixels in `labels.png`.
    pub pixels: usize,
    /// The matched detection's id and pixel count.
    pub det: Option<(String, usize)>,
    /// Split.
    pub split: bool,
    /// IoU with its detection, or the best IoU with any detection when missed.
    pub iou: f64,
    /// Centroid error (m) against the surface centroid when found and the truth has one.
    pub centroid_error: Option<f64>,
    /// Centroid error (m) against the per-pixel mean of the visible points.
    pub centroid_error_pixel: Option<f64>,
    /// Per check of [`CHECKS`] the config runs.
    pub checks: Vec<CheckScore>,
}

/// A spurious detection's row.
#[derive(Debug, Clone, PartialEq)]
pub struct SpuriousScore {
    /// Detection id.
    pub id: String,
    /// Its pixels.
    pub pixels: usize,
    /// Its verdicts.
    pub verdicts: Vec<Verdict>,
}

/// One scene's scores.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneScore {
    /// Scene id.
    pub id: String,
    /// Generator seed, if known.
    pub seed: Option<u64>,
    /// Detections reported.
    pub detections: usize,
    /// True objects.
    pub objects: Vec<ObjectScore>,
    /// Spurious detections.
    pub spurious: Vec<SpuriousScore>,
    /// Why perception failed on this scene, if it did.
    pub error: Option<String>,
    /// Wall time of the whole `perceive` call (ms).
    pub whole_ms: f64,
    /// Wall time per stage (ms), in plan order.
    pub stage_ms: Vec<(String, f64)>,
}

/// A feasibility check as a function of the object and the tool.
pub type CheckFn = Box<dyn Fn(&ObjectView, &Tool) -> guider_tool::Verdict + Send + Sync>;

/// A check built from a feasibility stage of the config, to run on exact masks.
pub struct ExactCheck {
    /// Its name (`bbox`, `morph`, `adv`).
    pub name: &'static str,
    /// The check (its [`FeasibilityCheck::check`]).
    pub check: CheckFn,
    /// The stage's tool.
    pub tool: Tool,
}

/// The config's `feas.bbox`, `feas.morph` and `feas.adv` stages whose tool lists their check, as
/// checks (in [`CHECKS`] order).
pub fn exact_checks(plan: &Plan) -> Result<Vec<ExactCheck>, EvalError> {
    let mut out: Vec<ExactCheck> = Vec::new();
    for name in CHECKS {
        let Some(st) = plan
            .stages
            .iter()
            .find(|s| s.spec.name == format!("feas.{name}"))
        else {
            continue;
        };
        let bad = |e: guider_core::ParamError| {
            EvalError::Usage(format!(
                "{}: stage `{}`: {e}",
                plan.source.display(),
                st.name
            ))
        };
        let (tool, rest) = take_tool(&st.params).map_err(bad)?;
        if !tool.applies(name) {
            continue;
        }
        fn boxed<C: FeasibilityCheck + 'static>(c: C) -> CheckFn {
            Box::new(move |v, t| c.check(v, t))
        }
        let check = match name {
            "bbox" => boxed(BboxFeasibility {
                cfg: guider_core::params::parse::<BboxConfig>(&rest).map_err(bad)?,
            }),
            "morph" => boxed(MorphFeasibility {
                cfg: guider_core::params::parse::<MorphConfig>(&rest).map_err(bad)?,
            }),
            _ => boxed(AdvFeasibility {
                cfg: guider_core::params::parse::<AdvConfig>(&rest).map_err(bad)?,
            }),
        };
        out.push(ExactCheck { name, check, tool });
    }
    Ok(out)
}

/// `guider perception-bench`: runs the benchmark and returns the text to print.
pub fn perception_bench(source: &ConfigSource, args: &BenchArgs) -> Result<String, EvalError> {
    let report = run(source, args)?;
    let s = totals(&report.scenes, &report.checks);
    Ok(format!(
        "{} scenes, {} objects: {:.1} % found, {:.1} % split, {:.3} spurious per scene, median centroid error {}; {} failed; outputs in {}\n",
        report.scenes.len(),
        s.objects,
        pct(s.found, s.objects),
        pct(s.split, s.objects),
        s.spurious as f64 / report.scenes.len().max(1) as f64,
        fmt_mm(s.median_centroid),
        s.failures,
        args.out.display()
    ))
}

/// What a benchmark run produced.
#[derive(Debug, Clone)]
pub struct BenchReport {
    /// Per scene, in order.
    pub scenes: Vec<SceneScore>,
    /// The checks scored (names).
    pub checks: Vec<&'static str>,
    /// The scene-set hash.
    pub hash: u64,
}

/// The most scenes one benchmark renders: 10⁵ (about a day of work here and 100 GB of scenes);
/// more is a typo.
pub const MAX_SCENES: u32 = 100_000;

/// Runs the benchmark and writes every output (see the module doc).
pub fn run(source: &ConfigSource, args: &BenchArgs) -> Result<BenchReport, EvalError> {
    if let Source::Generate { scenes, .. } = args.source {
        if scenes == 0 || scenes > MAX_SCENES {
            return Err(EvalError::Usage(format!(
                "--scenes {scenes}: expected 1 to {MAX_SCENES} scenes"
            )));
        }
    }
    let plan = source.load(args.config)?;
    let checks = exact_checks(&plan)?;
    let names: Vec<&'static str> = checks.iter().map(|c| c.name).collect();
    std::fs::create_dir_all(args.out).map_err(out_err(args.out))?;
    let (scene_root, ids) = match args.source {
        Source::Generate { scenes, seed } => {
            let root = args.out.join("scenes");
            let bar = crate::progress::progress_bar(
                scenes as usize,
                "rendering",
                "scenes",
                args.progress,
            );
            let mut ids = Vec::new();
            for i in 0..scenes {
                let id = format!("s{i:04}");
                write_scene(&root.join(&id), seed, i as u64)?;
                ids.push(id);
                bar.inc(1);
            }
            bar.finish_and_clear();
            (root, ids)
        }
        Source::From(dir) => {
            guider_bag::output_dir::require_complete(dir)?;
            let root = dir.join("scenes");
            (root.clone(), list_scenes(&root)?)
        }
    };
    // Read and check every scene's truth before running anything.
    let mut inputs = Vec::new();
    for id in &ids {
        inputs.push(SceneInput::load(&scene_root.join(id))?);
    }
    let hash = scene_set_hash(&scene_root, &ids)?;
    let bar = crate::progress::progress_bar(ids.len(), "perceiving", "scenes", args.progress);
    let mut scenes = Vec::new();
    for (id, input) in ids.iter().zip(&inputs) {
        let out = args.out.join("scenes").join(id).join("out");
        scenes.push(score_scene(
            source,
            id,
            input,
            &out,
            args.config,
            &checks,
            args.stage_images,
        ));
        bar.inc(1);
    }
    bar.finish_and_clear();
    write_reports(args, &scenes, &names, hash, &plan)?;
    Ok(BenchReport {
        scenes,
        checks: names,
        hash,
    })
}

/// Scene folders under `root`, sorted by name.
fn list_scenes(root: &Path) -> Result<Vec<String>, EvalError> {
    let rd = std::fs::read_dir(root).map_err(|e| {
        input_err(
            root,
            format!("cannot read the scene folder: {e}; expected DIR/scenes/<scene_id>/ as `guider perception-bench --out DIR` writes"),
        )
    })?;
    let mut ids: Vec<String> = rd
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    ids.sort();
    if ids.is_empty() {
        return Err(input_err(
            root,
            "no scene folder; expected DIR/scenes/<scene_id>/{rgb.png, depth.png, camera.yaml, truth.json, labels.png}",
        ));
    }
    Ok(ids)
}

/// Renders scene `index` of benchmark `seed` into `dir`.
pub fn write_scene(dir: &Path, seed: u64, index: u64) -> Result<GeneratedScene, EvalError> {
    let run = |e: String| EvalError::Run(format!("scene {index}: {e}"));
    let g = generate(scene_seed(seed, index), &SceneGenConfig::default())
        .map_err(|e| run(e.to_string()))?;
    let r = render(&g.scene, &g.camera, &g.noise, g.noise_seed).map_err(|e| run(e.to_string()))?;
    let exact =
        render(&g.scene, &g.camera, &DepthNoise::none(), 0).map_err(|e| run(e.to_string()))?;
    let centroids = visible_centroids(&g.scene, &g.camera).map_err(|e| run(e.to_string()))?;
    let surface = surface_centroids(&g.scene, &g.camera).map_err(|e| run(e.to_string()))?;
    std::fs::create_dir_all(dir).map_err(out_err(dir))?;
    let io = |f: &str| {
        let p = dir.join(f);
        move |e: std::io::Error| EvalError::Output(p.clone(), e.to_string())
    };
    guider_bag::formats::vision::save_rgb_png(&dir.join("rgb.png"), &r.rgb)
        .map_err(io("rgb.png"))?;
    guider_bag::formats::vision::save_depth_png(&dir.join("depth.png"), &r.depth)
        .map_err(io("depth.png"))?;
    guider_bag::formats::vision::save_camera_info(
        &dir.join("camera.yaml"),
        &g.camera.intrinsics,
        "d435i",
    )
    .map_err(io("camera.yaml"))?;
    guider_bag::formats::vision::save_pose_json(&dir.join("pose.json"), &g.camera.pose)
        .map_err(io("pose.json"))?;
    let labels = DepthImage {
        width: r.rgb.width,
        height: r.rgb.height,
        mm: r.labels.clone(),
    };
    guider_bag::formats::vision::save_depth_png(&dir.join("labels.png"), &labels)
        .map_err(io("labels.png"))?;
    let k = g.camera.intrinsics;
    let objects = g
        .objects
        .iter()
        .map(|o| {
            let mask = label_mask(&r.labels, o.label, k.width, k.height);
            TruthObject {
                label: o.label,
                name: Some(o.name.clone()),
                class: Some(o.class.name().to_string()),
                dims: o.dims.clone(),
                position: Some(o.position),
                yaw: Some(o.yaw),
                height: Some(o.height),
                colour: Some(o.colour),
                truth: Some(o.truth),
                surface_centroid: surface[o.label as usize - 1],
                visible_centroid: centroids[o.label as usize - 1],
                visible_pixels: Some(mask.count()),
                median_true_depth: metric_scale(&mask, &exact.depth, &k).map(|g| g * k.fx),
            }
        })
        .collect();
    let truth = TruthFile {
        seed: Some(g.seed),
        bench_seed: Some(seed),
        index: Some(index),
        noise_seed: Some(g.noise_seed),
        table_label: Some(1),
        table_height: Some(g.table_z),
        near_pairs: g
            .near_pairs
            .iter()
            .map(|&(a, b)| [g.objects[a].label, g.objects[b].label])
            .collect(),
        objects,
    };
    let f = dir.join("truth.json");
    guider_bag::atomic::write(
        &f,
        serde_json::to_string_pretty(&truth).expect("json") + "\n",
    )
    .map_err(out_err(&f))?;
    Ok(g)
}

/// The pixels of `label`.
fn label_mask(labels: &[u16], label: u16, width: u32, height: u32) -> Mask {
    Mask {
        width,
        height,
        data: labels.iter().map(|&l| l == label).collect(),
    }
}

/// One scene's files, read and checked.
struct SceneInput {
    dir: PathBuf,
    truth: TruthFile,
    labels: Vec<u16>,
    depth: DepthImage,
    intrinsics: Intrinsics,
}

impl SceneInput {
    fn load(dir: &Path) -> Result<Self, EvalError> {
        for f in [
            "rgb.png",
            "depth.png",
            "camera.yaml",
            "truth.json",
            "labels.png",
        ] {
            let p = dir.join(f);
            if !p.is_file() {
                return Err(input_err(
                    &p,
                    "missing; a scene folder holds rgb.png, depth.png, camera.yaml, truth.json, labels.png (and pose.json)",
                ));
            }
        }
        let tf = dir.join("truth.json");
        let text = std::fs::read_to_string(&tf)
            .map_err(|e| input_err(&tf, format!("cannot read: {e}")))?;
        let truth: TruthFile = serde_json::from_str(&text).map_err(|e| {
            input_err(
                &tf,
                format!("expected {{\"objects\": [{{\"label\": <u16>, ...}}, ...]}}: {e}"),
            )
        })?;
        let intrinsics = guider_bag::formats::vision::load_camera_info(&dir.join("camera.yaml"))?;
        let depth = guider_bag::formats::vision::load_depth_png(&dir.join("depth.png"))?;
        let lf = dir.join("labels.png");
        let labels = load_labels(&lf)?;
        if (labels.width, labels.height) != (intrinsics.width, intrinsics.height) {
            return Err(input_err(
                &lf,
                format!(
                    "labels are {}×{} but the camera is {}×{}; expected the same size",
                    labels.width, labels.height, intrinsics.width, intrinsics.height
                ),
            ));
        }
        let mut seen = std::collections::BTreeSet::new();
        for o in &truth.objects {
            if o.label == 0 || !seen.insert(o.label) {
                return Err(input_err(
                    &tf,
                    format!("object label {}: expected unique labels ≥ 1", o.label),
                ));
            }
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            truth,
            labels: labels.mm,
            depth,
            intrinsics,
        })
    }
}

/// Reads a 16-bit grayscale label image.
fn load_labels(path: &Path) -> Result<DepthImage, EvalError> {
    const WHAT: &str = "a 16-bit grayscale PNG of instance labels";
    let img = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .map_err(|e| input_err(path, format!("cannot read {WHAT}: {e}")))?
        .decode()
        .map_err(|e| input_err(path, format!("expected {WHAT}: {e}")))?;
    match img {
        image::DynamicImage::ImageLuma16(b) => Ok(DepthImage {
            width: b.width(),
            height: b.height(),
            mm: b.into_raw(),
        }),
        other => Err(input_err(
            path,
            format!("expected {WHAT}, found {:?} pixels", other.color()),
        )),
    }
}

/// FNV-1a, 64 bit.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// The scene-set hash: FNV-1a over every scene's id and its input files ([`SCENE_FILES`], each
/// as name, byte length, bytes; a missing `pose.json` as its name and length 0).
pub fn scene_set_hash(root: &Path, ids: &[String]) -> Result<u64, EvalError> {
    let mut h = Fnv::new();
    for id in ids {
        h.write(id.as_bytes());
        for f in SCENE_FILES {
            let p = root.join(id).join(f);
            let bytes = if p.is_file() {
                std::fs::read(&p).map_err(|e| input_err(&p, format!("cannot read: {e}")))?
            } else {
                Vec::new()
            };
            h.write(f.as_bytes());
            h.write(&(bytes.len() as u64).to_le_bytes());
            h.write(&bytes);
        }
    }
    Ok(h.0)
}

/// The verdicts of `objects.json` by object id and check.
fn read_verdicts(path: &Path) -> Result<BTreeMap<String, BTreeMap<String, Verdict>>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out = BTreeMap::new();
    for o in v.as_array().into_iter().flatten() {
        let Some(id) = o.get("id").and_then(|x| x.as_str()) else {
            continue;
        };
        let mut m = BTreeMap::new();
        if let Some(f) = o.get("feasible").and_then(|x| x.as_object()) {
            for (k, x) in f {
                let verdict = match x {
                    serde_json::Value::Bool(b) => Verdict::Is(*b),
                    _ => Verdict::Null,
                };
                m.insert(k.clone(), verdict);
            }
        }
        out.insert(id.to_string(), m);
    }
    Ok(out)
}

/// Runs perception on one scene and scores it. A perception failure is recorded, not raised.
fn score_scene(
    source: &ConfigSource,
    id: &str,
    input: &SceneInput,
    out: &Path,
    config: Option<&Path>,
    checks: &[ExactCheck],
    stage_images: bool,
) -> SceneScore {
    let pose = input.dir.join("pose.json");
    let t0 = Instant::now();
    let result = crate::perceive::perceive_with(
        source,
        &input.dir.join("rgb.png"),
        &input.dir.join("depth.png"),
        &input.dir.join("camera.yaml"),
        pose.is_file().then_some(pose.as_path()),
        config,
        out,
        crate::perceive::PerceiveOutputs {
            stage_npy: false,
            stage_images,
        },
    );
    let whole_ms = t0.elapsed().as_secs_f64() * 1e3;
    let (dets, stage_ms, error) = match result {
        Ok(s) => {
            let stage_ms = s
                .stage_times
                .iter()
                .map(|t| (t.name.clone(), t.total.as_secs_f64() * 1e3))
                .collect();
            (s.detections.objects, stage_ms, None)
        }
        Err(e) => (Vec::new(), Vec::new(), Some(e.to_string())),
    };
    let (verdicts, error) = if error.is_none() {
        match read_verdicts(&out.join("objects.json")) {
            Ok(v) => (v, None),
            Err(e) => (BTreeMap::new(), Some(e)),
        }
    } else {
        (BTreeMap::new(), error)
    };
    let masks: Vec<&[bool]> = dets.iter().map(|d| d.mask.data.as_slice()).collect();
    let truth_labels: Vec<u16> = input.truth.objects.iter().map(|o| o.label).collect();
    let ov = Overlaps::new(&input.labels, &truth_labels, &masks);
    let m = match_greedy(&ov, MIN_IOU, SPLIT_COVER);
    let verdict_of = |det: usize, check: &str| -> Verdict {
        verdicts
            .get(&dets[det].id)
            .and_then(|v| v.get(check))
            .copied()
            .unwrap_or(Verdict::Absent)
    };
    let k = input.intrinsics;
    let objects = input
        .truth
        .objects
        .iter()
        .enumerate()
        .map(|(t, o)| {
            let det = m.truth_to_det[t];
            let iou = match det {
                Some(d) => ov.iou(t, d),
                None => (0..dets.len()).map(|d| ov.iou(t, d)).fold(0.0, f64::max),
            };
            let error_to = |c: Option<[f64; 3]>| {
                let (c, p) = (c?, dets[det?].centroid);
                Some(((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt())
            };
            let centroid_error = error_to(o.surface_centroid.or(o.visible_centroid));
            let centroid_error_pixel = error_to(o.visible_centroid);
            let mask = label_mask(&input.labels, o.label, k.width, k.height);
            let gamma = match o.median_true_depth {
                Some(z) => z / k.fx,
                None => metric_scale(&mask, &input.depth, &k).unwrap_or(f64::NAN),
            };
            let view = ObjectView {
                mask: &mask,
                depth: &input.depth,
                intrinsics: &k,
                gamma,
            };
            let checks = checks
                .iter()
                .map(|c| {
                    let verdict = det.map_or(Verdict::Absent, |d| verdict_of(d, c.name));
                    let value = o.truth.and_then(|t| t.value(c.name));
                    let physical = value.and_then(|v| {
                        let th = PhysicalTruth::threshold(c.name, c.tool.jaw_opening)?;
                        if judged(v, th, BAND) {
                            o.truth.and_then(|t| t.feasible(c.name, c.tool.jaw_opening))
                        } else {
                            None
                        }
                    });
                    let exact = (ov.truth_px[t] > 0)
                        .then(|| (c.check)(&view, &c.tool))
                        .and_then(|v| v.error.is_none().then_some(v.feasible));
                    CheckScore {
                        verdict,
                        value,
                        physical,
                        exact,
                        vs_physical: det.map(|_| Agreement::of(verdict.as_option(), physical)),
                        vs_exact: det.map(|_| Agreement::of(verdict.as_option(), exact)),
                    }
                })
                .collect();
            ObjectScore {
                truth: o.clone(),
                pixels: ov.truth_px[t],
                det: det.map(|d| (dets[d].id.clone(), ov.det_px[d])),
                split: m.split[t],
                iou,
                centroid_error,
                centroid_error_pixel,
                checks,
            }
        })
        .collect();
    let spurious = (0..dets.len())
        .filter(|&d| m.spurious[d])
        .map(|d| SpuriousScore {
            id: dets[d].id.clone(),
            pixels: ov.det_px[d],
            verdicts: checks.iter().map(|c| verdict_of(d, c.name)).collect(),
        })
        .collect();
    SceneScore {
        id: id.to_string(),
        seed: input.truth.seed,
        detections: dets.len(),
        objects,
        spurious,
        error,
        whole_ms,
        stage_ms,
    }
}

/// Counts of one check against one truth.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CheckTally {
    /// Judged objects (found, truth judged).
    pub judged: usize,
    /// Right verdicts.
    pub right: usize,
    /// Wrong verdicts.
    pub wrong: usize,
    /// `null` verdicts on judged objects.
    pub null: usize,
    /// Found objects whose truth is not judged.
    pub not_judged: usize,
}

impl CheckTally {
    fn add(&mut self, a: Option<Agreement>) {
        match a {
            None => {}
            Some(Agreement::NotJudged) => self.not_judged += 1,
            Some(x) => {
                self.judged += 1;
                match x {
                    Agreement::Right => self.right += 1,
                    Agreement::Wrong => self.wrong += 1,
                    _ => self.null += 1,
                }
            }
        }
    }
}

/// Totals over the scenes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Totals {
    /// True objects.
    pub objects: usize,
    /// Found.
    pub found: usize,
    /// Split.
    pub split: usize,
    /// Spurious detections.
    pub spurious: usize,
    /// Scenes whose perception failed.
    pub failures: usize,
    /// Median IoU of found objects.
    pub median_iou: Option<f64>,
    /// Median centroid error of found objects (m), against the surface centroid.
    pub median_centroid: Option<f64>,
    /// Median centroid error of found objects (m), against the per-pixel mean.
    pub median_centroid_pixel: Option<f64>,
    /// Per check: (physical, exact).
    pub checks: Vec<(CheckTally, CheckTally)>,
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    })
}

/// The totals of a run.
pub fn totals(scenes: &[SceneScore], checks: &[&str]) -> Totals {
    let mut t = Totals {
        checks: vec![Default::default(); checks.len()],
        ..Default::default()
    };
    let (mut ious, mut errs, mut errs_px) = (Vec::new(), Vec::new(), Vec::new());
    for s in scenes {
        t.failures += s.error.is_some() as usize;
        t.spurious += s.spurious.len();
        for o in &s.objects {
            t.objects += 1;
            t.split += o.split as usize;
            if o.det.is_some() {
                t.found += 1;
                ious.push(o.iou);
                errs.extend(o.centroid_error);
                errs_px.extend(o.centroid_error_pixel);
            }
            for (c, cs) in o.checks.iter().enumerate() {
                t.checks[c].0.add(cs.vs_physical);
                t.checks[c].1.add(cs.vs_exact);
            }
        }
    }
    t.median_iou = median(ious);
    t.median_centroid = median(errs);
    t.median_centroid_pixel = median(errs_px);
    t
}

fn pct(a: usize, b: usize) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        100.0 * a as f64 / b as f64
    }
}

fn fmt_mm(v: Option<f64>) -> String {
    v.map_or("-".into(), |m| format!("{:.1} mm", m * 1e3))
}

fn opt_f(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x:.6}"))
}

fn opt_b(v: Option<bool>) -> &'static str {
    match v {
        None => "",
        Some(true) => "true",
        Some(false) => "false",
    }
}

fn agree(a: Option<Agreement>) -> &'static str {
    a.map_or("", Agreement::name)
}

/// Writes scenes.csv, objects.csv, timings.csv, summary.md and summary.png.
fn write_reports(
    args: &BenchArgs,
    scenes: &[SceneScore],
    checks: &[&'static str],
    hash: u64,
    plan: &Plan,
) -> Result<(), EvalError> {
    let out = args.out;
    let csv_err = |p: &Path| {
        let p = p.to_path_buf();
        move |e: csv::Error| EvalError::Output(p.clone(), e.to_string())
    };
    // scenes.csv
    let f = out.join("scenes.csv");
    let mut w = guider_bag::atomic::csv_writer(&f).map_err(out_err(&f))?;
    let mut head: Vec<String> = [
        "scene",
        "seed",
        "objects",
        "detections",
        "found",
        "missed",
        "split",
        "spurious",
        "median_iou",
        "median_centroid_error_m",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for c in checks {
        for k in [
            "physical_judged",
            "physical_right",
            "exact_judged",
            "exact_right",
        ] {
            head.push(format!("{c}_{k}"));
        }
    }
    head.push("error".into());
    w.write_record(&head).map_err(csv_err(&f))?;
    for s in scenes {
        let t = totals(std::slice::from_ref(s), checks);
        let mut row = vec![
            s.id.clone(),
            s.seed.map_or(String::new(), |x| x.to_string()),
            t.objects.to_string(),
            s.detections.to_string(),
            t.found.to_string(),
            (t.objects - t.found).to_string(),
            t.split.to_string(),
            t.spurious.to_string(),
            opt_f(t.median_iou),
            opt_f(t.median_centroid),
        ];
        for (p, e) in &t.checks {
            row.extend([p.judged, p.right, e.judged, e.right].map(|x| x.to_string()));
        }
        row.push(s.error.clone().unwrap_or_default().replace('\n', " "));
        w.write_record(&row).map_err(csv_err(&f))?;
    }
    guider_bag::atomic::finish_csv(w).map_err(out_err(&f))?;

    // objects.csv
    let f = out.join("objects.csv");
    let mut w = guider_bag::atomic::csv_writer(&f).map_err(out_err(&f))?;
    let mut head: Vec<String> = [
        "scene",
        "kind",
        "label",
        "name",
        "class",
        "pixels",
        "detection",
        "detection_pixels",
        "found",
        "split",
        "iou",
        "centroid_error_m",
        "centroid_error_pixel_m",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for c in checks {
        for k in [
            "verdict",
            "value_m",
            "physical",
            "exact",
            "vs_physical",
            "vs_exact",
        ] {
            head.push(format!("{c}_{k}"));
        }
    }
    w.write_record(&head).map_err(csv_err(&f))?;
    for s in scenes {
        for o in &s.objects {
            let mut row = vec![
                s.id.clone(),
                "truth".into(),
                o.truth.label.to_string(),
                o.truth.name.clone().unwrap_or_default(),
                o.truth.class.clone().unwrap_or_default(),
                o.pixels.to_string(),
                o.det.as_ref().map_or(String::new(), |d| d.0.clone()),
                o.det.as_ref().map_or(String::new(), |d| d.1.to_string()),
                (o.det.is_some() as u8).to_string(),
                (o.split as u8).to_string(),
                format!("{:.6}", o.iou),
                opt_f(o.centroid_error),
                opt_f(o.centroid_error_pixel),
            ];
            for c in &o.checks {
                row.extend([
                    c.verdict.name().to_string(),
                    opt_f(c.value),
                    opt_b(c.physical).to_string(),
                    opt_b(c.exact).to_string(),
                    agree(c.vs_physical).to_string(),
                    agree(c.vs_exact).to_string(),
                ]);
            }
            w.write_record(&row).map_err(csv_err(&f))?;
        }
        for d in &s.spurious {
            let mut row = vec![
                s.id.clone(),
                "spurious".into(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                d.id.clone(),
                d.pixels.to_string(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
                String::new(),
            ];
            for v in &d.verdicts {
                row.extend([
                    v.name().to_string(),
                    String::new(),
                    String::new(),
                    String::new(),
                    String::new(),
                    String::new(),
                ]);
            }
            w.write_record(&row).map_err(csv_err(&f))?;
        }
    }
    guider_bag::atomic::finish_csv(w).map_err(out_err(&f))?;

    // timings.csv: the stage names of the first scene that ran, in plan order.
    let stages: Vec<String> = scenes
        .iter()
        .find(|s| !s.stage_ms.is_empty())
        .map(|s| s.stage_ms.iter().map(|x| x.0.clone()).collect())
        .unwrap_or_default();
    let f = out.join("timings.csv");
    let mut w = guider_bag::atomic::csv_writer(&f).map_err(out_err(&f))?;
    let mut head = vec!["scene".to_string(), "whole_ms".to_string()];
    head.extend(stages.iter().map(|s| format!("{s}_ms")));
    w.write_record(&head).map_err(csv_err(&f))?;
    for s in scenes {
        let by: BTreeMap<&str, f64> = s.stage_ms.iter().map(|(n, t)| (n.as_str(), *t)).collect();
        let mut row = vec![s.id.clone(), format!("{:.3}", s.whole_ms)];
        row.extend(stages.iter().map(|n| {
            by.get(n.as_str())
                .map_or(String::new(), |t| format!("{t:.3}"))
        }));
        w.write_record(&row).map_err(csv_err(&f))?;
    }
    guider_bag::atomic::finish_csv(w).map_err(out_err(&f))?;

    // summary.md
    let t = totals(scenes, checks);
    let n = scenes.len();
    let mut md = String::from("# Perception benchmark\n\n");
    match args.source {
        Source::Generate {
            scenes: count,
            seed,
        } => {
            let _ = writeln!(md, "- scenes: {count} rendered from seed {seed}");
        }
        Source::From(dir) => {
            let _ = writeln!(md, "- scenes: {n} from `{}`", dir.display());
        }
    }
    let _ = writeln!(
        md,
        "- scene-set hash (FNV-1a 64 over every scene's input files): `{hash:016x}`"
    );
    let _ = writeln!(
        md,
        "- config: `{}`",
        args.config.map_or_else(
            || "built-in configs/guider.toml".to_string(),
            |p| p.display().to_string()
        )
    );
    let _ = writeln!(md, "- perception failures: {}", t.failures);
    let _ = writeln!(md, "\n| metric | value |\n|---|---|");
    let _ = writeln!(md, "| true objects | {} |", t.objects);
    let _ = writeln!(
        md,
        "| found (IoU ≥ {MIN_IOU}, one-to-one) | {} ({:.1} %) |",
        t.found,
        pct(t.found, t.objects)
    );
    let _ = writeln!(md, "| missed | {} |", t.objects - t.found);
    let _ = writeln!(
        md,
        "| split (≥ 2 detections each ≥ {:.0} % of the object) | {} ({:.1} %) |",
        SPLIT_COVER * 100.0,
        t.split,
        pct(t.split, t.objects)
    );
    let _ = writeln!(
        md,
        "| spurious detections | {} ({:.3} per scene) |",
        t.spurious,
        t.spurious as f64 / n.max(1) as f64
    );
    let _ = writeln!(
        md,
        "| median mask IoU of found objects | {} |",
        t.median_iou.map_or("-".into(), |x| format!("{x:.3}"))
    );
    let _ = writeln!(
        md,
        "| median centroid error of found objects (surface centroid) | {} |",
        fmt_mm(t.median_centroid)
    );
    let _ = writeln!(
        md,
        "| median centroid error of found objects (per-pixel mean) | {} |",
        fmt_mm(t.median_centroid_pixel)
    );
    let _ = writeln!(
        md,
        "\nFeasibility verdicts on found objects. Physical truth: the catalogue's analytic value against the tool's threshold; objects within {:.0} % of the threshold or without a value are not judged. Exact: the same check on the exact label mask with the exact scale. A `null` verdict on a judged object counts as not right.\n",
        BAND * 100.0
    );
    let _ = writeln!(md, "| check | judged (physical) | right | wrong | null | accuracy | not judged | judged (exact) | right | accuracy |\n|---|---|---|---|---|---|---|---|---|---|");
    for (c, (p, e)) in checks.iter().zip(&t.checks) {
        let _ = writeln!(
            md,
            "| {c} | {} | {} | {} | {} | {:.1} % | {} | {} | {} | {:.1} % |",
            p.judged,
            p.right,
            p.wrong,
            p.null,
            pct(p.right, p.judged),
            p.not_judged,
            e.judged,
            e.right,
            pct(e.right, e.judged)
        );
    }
    // Per class: found and physical accuracy.
    let mut by_class: BTreeMap<String, (usize, usize, Vec<CheckTally>)> = BTreeMap::new();
    for s in scenes {
        for o in &s.objects {
            let e = by_class
                .entry(o.truth.class.clone().unwrap_or_else(|| "-".into()))
                .or_insert_with(|| (0, 0, vec![CheckTally::default(); checks.len()]));
            e.0 += 1;
            e.1 += o.det.is_some() as usize;
            for (c, cs) in o.checks.iter().enumerate() {
                e.2[c].add(cs.vs_physical);
            }
        }
    }
    let _ = write!(
        md,
        "\nPer class (physical truth: right / judged).\n\n| class | objects | found |"
    );
    for c in checks {
        let _ = write!(md, " {c} |");
    }
    let _ = write!(md, "\n|---|---|---|");
    for _ in checks {
        md.push_str("---|");
    }
    md.push('\n');
    for (class, (n_obj, found, tallies)) in &by_class {
        let _ = write!(md, "| {class} | {n_obj} | {found} |");
        for x in tallies {
            let _ = write!(md, " {} / {} |", x.right, x.judged);
        }
        md.push('\n');
    }
    let _ = writeln!(
        md,
        "\nConfig stages: {}.",
        plan.stages
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    // Timing (not deterministic).
    let _ = writeln!(
        md,
        "\n## Timing (wall time, not reproducible; per scene in timings.csv)\n"
    );
    let _ = writeln!(md, "| what | median (ms) |\n|---|---|");
    let _ = writeln!(
        md,
        "| whole `perceive` call | {} |",
        median(
            scenes
                .iter()
                .filter(|s| s.error.is_none())
                .map(|s| s.whole_ms)
                .collect()
        )
        .map_or("-".into(), |x| format!("{x:.1}"))
    );
    for st in &stages {
        let v: Vec<f64> = scenes
            .iter()
            .filter_map(|s| s.stage_ms.iter().find(|x| &x.0 == st).map(|x| x.1))
            .collect();
        let _ = writeln!(
            md,
            "| stage `{st}` | {} |",
            median(v).map_or("-".into(), |x| format!("{x:.1}"))
        );
    }
    let f = out.join("summary.md");
    guider_bag::atomic::write(&f, md).map_err(out_err(&f))?;

    // summary.png: per scene, the found share and every check's physical accuracy.
    let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let mut ids = vec!["found".to_string()];
    let mut series = vec![scenes
        .iter()
        .map(|s| {
            let t = totals(std::slice::from_ref(s), checks);
            t.found as f64 / t.objects.max(1) as f64
        })
        .collect::<Vec<f64>>()];
    for (c, name) in checks.iter().enumerate() {
        ids.push(format!("{name} right (physical)"));
        series.push(
            scenes
                .iter()
                .map(|s| {
                    let t = totals(std::slice::from_ref(s), checks);
                    let p = t.checks[c].0;
                    if p.judged == 0 {
                        f64::NAN
                    } else {
                        p.right as f64 / p.judged as f64
                    }
                })
                .collect(),
        );
    }
    let f = out.join("summary.png");
    crate::plot::series_png(
        &f,
        &x,
        &ids,
        &series,
        &[],
        "Perception benchmark per scene",
        ("scene index", "share of the scene's objects"),
    )
    .map_err(|e| EvalError::Output(f.clone(), e.to_string()))?;
    Ok(())
}
