//! The stage commands, running the same pipeline code the full evaluation runs.

use std::fmt;
use std::path::{Path, PathBuf};

use guider_core::{
    ConfigError, MapContext, Output, Pipeline, Plan, PortKind, RegionIndex, Registry, RunError,
    Streams,
};
use guider_eval::{ConfigSource, EvalError};

use guider_bag::formats::text::{self as io, InputError};

/// The default pipeline, built into the binary (`configs/guider.toml`).
pub const DEFAULT_CONFIG: &str = include_str!("../configs/guider.toml");

// The built-in pipeline and every tool file of `configs/tools/`, embedded so that an installed
// binary runs with no source tree (guider_core::builtin): the built-in config is
// `<built-in>/guider.toml` and its `tool = "tools/robotiq_2f85.toml"` resolves beside it.
// tests/it/configs.rs checks that every file of configs/tools/ is here.
macro_rules! builtin_file {
    ($name:literal) => {
        guider_core::inventory::submit! {
            guider_core::builtin::BuiltinFile {
                name: $name,
                text: include_str!(concat!("../configs/", $name)),
            }
        }
    };
}
builtin_file!("guider.toml");
builtin_file!("tools/robotiq_2f85.toml");
builtin_file!("tools/robotiq_2f140.toml");
builtin_file!("tools/suction_cup_30mm.toml");

/// Any error a command reports; all are the user's to fix and exit with code 2.
#[derive(Debug)]
pub enum CliError {
    /// A config error.
    Config(ConfigError),
    /// A bad input file.
    Input(InputError),
    /// The pipeline failed while running.
    Run(String),
    /// An output could not be written.
    Output(PathBuf, String),
    /// Something else the user asked for cannot be done.
    Usage(String),
    /// An evaluation step failed (its message is already the one line to print).
    Eval(EvalError),
    /// An output folder that cannot be used (it holds an input, a stranger's files, ...).
    OutDir(guider_bag::output_dir::OutputDirError),
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Config(e) => write!(f, "{e}"),
            CliError::Input(e) => write!(f, "{e}"),
            CliError::Run(m) => write!(f, "{m}"),
            CliError::Output(p, m) => write!(f, "{}: cannot write output: {m}", p.display()),
            CliError::Usage(m) => write!(f, "{m}"),
            CliError::Eval(e) => write!(f, "{e}"),
            CliError::OutDir(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for CliError {}

impl From<ConfigError> for CliError {
    fn from(e: ConfigError) -> Self {
        CliError::Config(e)
    }
}
impl From<InputError> for CliError {
    fn from(e: InputError) -> Self {
        CliError::Input(e)
    }
}
impl From<EvalError> for CliError {
    fn from(e: EvalError) -> Self {
        CliError::Eval(e)
    }
}
impl From<guider_bag::output_dir::OutputDirError> for CliError {
    fn from(e: guider_bag::output_dir::OutputDirError) -> Self {
        CliError::OutDir(e)
    }
}
impl From<RunError> for CliError {
    fn from(e: RunError) -> Self {
        CliError::Run(e.to_string())
    }
}

pub(crate) fn out_err(p: &Path) -> impl Fn(std::io::Error) -> CliError + '_ {
    move |e| CliError::Output(p.to_path_buf(), e.to_string())
}

/// A bad input file with no line to point at.
pub(crate) fn input_err(file: &Path, msg: impl Into<String>) -> CliError {
    CliError::Input(InputError {
        file: file.to_path_buf(),
        line: None,
        msg: msg.into(),
    })
}

/// The registry of every linked plugin.
pub fn registry() -> Result<&'static Registry, CliError> {
    guider_cues::link();
    guider_fusion::link();
    guider_baselines::link();
    Registry::global().map_err(CliError::Usage)
}

pub use guider_eval::progress::progress_bar;

/// The registry and the built-in default config, for the evaluation library.
pub fn config_source() -> Result<ConfigSource, CliError> {
    Ok(ConfigSource {
        registry: registry()?,
        default_text: DEFAULT_CONFIG,
        // The built-in config's relative paths (its tool file) resolve beside it, among the
        // embedded files, so that it runs from any folder without the source tree.
        default_path: guider_core::builtin::path("guider.toml"),
    })
}

/// Runs an evaluation step with [`config_source`]; its error becomes the command's.
pub fn with_source<T>(
    f: impl FnOnce(&ConfigSource) -> Result<T, EvalError>,
) -> Result<T, CliError> {
    Ok(f(&config_source()?)?)
}

/// Loads a config file, or the built-in default when `None`; the program sections this binary
/// reads (`[metrics]`) are checked with the rest of the file.
pub fn load_plan(config: Option<&Path>) -> Result<Plan, CliError> {
    Ok(config_source()?.load(config)?)
}

/// `guider check CONFIG [--print-plan]`: the text to print on success.
pub fn check(config: &Path, print_plan: bool) -> Result<String, CliError> {
    let plan = load_plan(Some(config))?;
    // What `replay`, `evaluate` and `inspect` read from the plan beyond the stages.
    guider_bag::recording::InputSettings::from_plan(&plan)?;
    guider_eval::metrics::MetricsConfig::from_plan(&plan)?;
    if print_plan {
        Ok(plan.describe())
    } else {
        Ok(format!(
            "{}: ok ({} stages)\n",
            config.display(),
            plan.stages.len()
        ))
    }
}

/// `guider config`: a built-in file's text (`--print`, guider.toml by default), their list
/// (`--list`), or every one written under a folder (`--write DIR`, refusing to overwrite).
pub fn config(print: Option<&str>, list: bool, write: Option<&Path>) -> Result<String, CliError> {
    let files = guider_core::builtin::files();
    if list {
        return Ok(files.iter().map(|f| format!("{}\n", f.name)).collect());
    }
    if let Some(dir) = write {
        // Every target is checked before the first is written: all or nothing.
        for f in &files {
            let to = dir.join(f.name);
            if to.exists() {
                return Err(CliError::Usage(format!(
                    "{}: exists; `guider config --write` does not overwrite (choose an empty folder)",
                    to.display()
                )));
            }
        }
        let mut said = String::new();
        for f in &files {
            let to = dir.join(f.name);
            if let Some(parent) = to.parent() {
                std::fs::create_dir_all(parent).map_err(out_err(parent))?;
            }
            guider_bag::atomic::write(&to, f.text).map_err(out_err(&to))?;
            said += &format!("wrote {}\n", to.display());
        }
        return Ok(said);
    }
    let name = print.unwrap_or("guider.toml");
    files
        .iter()
        .find(|f| f.name == name)
        .map(|f| f.text.to_string())
        .ok_or_else(|| {
            let names: Vec<&str> = files.iter().map(|f| f.name).collect();
            CliError::Usage(format!(
                "--print {name}: no such built-in file; built in: {}",
                names.join(", ")
            ))
        })
}

/// `guider plugins`: every registered plugin with its parameters.
pub fn plugins() -> Result<String, CliError> {
    let reg = registry()?;
    let mut s = String::new();
    for p in reg.iter() {
        s += &format!(
            "{}\n    {}\n    paper: {}\n",
            p.name, p.description, p.paper
        );
        for port in p.inputs {
            s += &format!(
                "    input  {}{}: {} — {}\n",
                port.name,
                if port.many { "[]" } else { "" },
                port.kind.name(),
                port.doc
            );
        }
        s += &format!("    output {}\n", p.output.name());
        for q in p.params {
            s += &format!(
                "    {:<24} {:<16} {:<5} default {:<22} range {:<28} {}\n",
                q.key, q.symbol, q.unit, q.default, q.range, q.doc
            );
        }
        s.push('\n');
    }
    for sec in reg.sections() {
        s += &format!(
            "[{}] (config section)\n    {}\n    reaches: {}\n",
            sec.name,
            sec.description,
            sec.plugins.join(", ")
        );
        for q in sec.params {
            s += &format!(
                "    {:<24} {:<16} {:<5} default {:<22} range {:<28} {}\n",
                q.key, q.symbol, q.unit, q.default, q.range, q.doc
            );
        }
        s.push('\n');
    }
    Ok(s)
}

/// What `guider nav` produced.
#[derive(Debug, Clone, PartialEq)]
pub struct NavSummary {
    /// Number of ticks run.
    pub ticks: u64,
    /// One row per layer update: (t s, x m, y m, value, region name).
    pub peaks: Vec<(f64, f64, f64, f32, Option<String>)>,
}

/// `guider nav --map MAP.yaml --odom ODOM.csv [--config C] --out DIR`.
pub fn nav(
    map: &Path,
    odom: &Path,
    config: Option<&Path>,
    out: &Path,
) -> Result<NavSummary, CliError> {
    let mut plan = load_plan(config)?;
    let area = plan
        .area
        .ok_or_else(|| CliError::Usage(format!("{}: key `readout.area`: missing; `guider nav` needs the stage whose peak is the area intent", plan.source.display())))?;
    plan.retain_upstream_of(&[area]);
    let area = plan.area.expect("kept");
    let grid = io::load_map(map)?;
    let map_ctx = MapContext::new(grid, plan.map.object_max_extent);
    let odom_samples = io::load_odom(odom)?;
    // Odometry in another frame than the map's (or the wrong map): no sample on the map.
    let g = map_ctx.grid.geometry;
    let (x0, y0) = (g.origin[0], g.origin[1]);
    let (x1, y1) = (
        x0 + g.width as f64 * g.resolution,
        y0 + g.height as f64 * g.resolution,
    );
    if !odom_samples
        .iter()
        .any(|o| (x0..=x1).contains(&o.x) && (y0..=y1).contains(&o.y))
    {
        let o = &odom_samples[0];
        return Err(input_err(
            odom,
            format!(
                "no sample lies on the map {} (x in [{x0}, {x1}] m, y in [{y0}, {y1}] m; the first is at ({}, {})); expected odometry in the map's frame",
                map.display(),
                o.x,
                o.y
            ),
        ));
    }
    let path_xy: Vec<[f64; 2]> = odom_samples.iter().map(|o| [o.x, o.y]).collect();
    let streams = Streams::new(odom_samples, Vec::new()).map_err(|m| input_err(odom, m))?;
    streams
        .tick_count(plan.dt_ns)
        .map_err(|m| input_err(odom, m))?;
    let regions = RegionIndex::new(&plan.regions, &map_ctx);
    let names: Vec<String> = plan.stages.iter().map(|s| s.name.clone()).collect();
    let grid_stages: Vec<usize> = (0..plan.stages.len())
        .filter(|&i| plan.stages[i].spec.output == PortKind::Grid)
        .collect();
    let mut pipeline = Pipeline::new(plan);
    pipeline
        .setup(Some(&map_ctx), None)
        .map_err(|e| CliError::Run(e.to_string()))?;

    let mut peaks = Vec::new();
    let mut region_rows: Vec<String> = Vec::new();
    let ticks = pipeline.run(&streams, |r, p| -> Result<(), CliError> {
        if !r.fired[area] {
            return Ok(());
        }
        let h = p.handle(area);
        let g = h
            .grid()
            .ok_or_else(|| CliError::Run("area stage has no grid belief".into()))?;
        let t = r.t_ns as f64 / 1e9;
        if let Some(pk) = g.peak() {
            let [x, y] = g.geometry().centre(pk.cell);
            let ro = regions.read(g, Some(pk));
            let region = ro.peak_region.map(|i| regions.regions()[i].name.clone());
            if !regions.regions().is_empty() {
                let mut row = format!("{t},{}", region.clone().unwrap_or_default());
                for m in &ro.maxima {
                    row += &format!(",{}", m.map_or(0.0, |m| m.value));
                }
                region_rows.push(row);
            }
            peaks.push((t, x, y, pk.value, region));
        }
        Ok(())
    })?;

    std::fs::create_dir_all(out.join("layers")).map_err(out_err(out))?;
    let g = *map_ctx.geometry();
    let mut dense = vec![0.0f32; g.len()];
    for &i in &grid_stages {
        let h = pipeline.handle(i);
        let Some(belief) = h.grid() else { continue };
        belief.write_dense(&mut dense);
        let file = if i == area {
            out.join("belief.npy")
        } else {
            out.join("layers").join(format!("{}.npy", names[i]))
        };
        guider_bag::formats::npy::write_f32_2d(&file, g.height, g.width, &dense)
            .map_err(out_err(&file))?;
        if i == area {
            let peak = belief.peak().map(|p| g.centre(p.cell));
            let png = out.join("belief.png");
            guider_eval::plot::belief_png(
                &png,
                &dense,
                &g,
                &path_xy,
                peak,
                "Synergy Map (combined belief)",
            )
            .map_err(|e| CliError::Output(png.clone(), e.to_string()))?;
        }
    }
    let mut csv = String::from("t,x,y,value\n");
    for (t, x, y, v, _) in &peaks {
        csv += &format!("{t},{x},{y},{v}\n");
    }
    let f = out.join("peaks.csv");
    guider_bag::atomic::write(&f, csv).map_err(out_err(&f))?;
    if !regions.regions().is_empty() {
        let mut csv = String::from("t,peak_region");
        for r in regions.regions() {
            csv += &format!(",max_{}", r.name);
        }
        csv.push('\n');
        for row in &region_rows {
            csv += row;
            csv.push('\n');
        }
        let f = out.join("regions.csv");
        guider_bag::atomic::write(&f, csv).map_err(out_err(&f))?;
    }
    Ok(NavSummary { ticks, peaks })
}

/// What `guider eef` produced.
#[derive(Debug, Clone, PartialEq)]
pub struct EefSummary {
    /// Object ids, input order.
    pub ids: Vec<String>,
    /// Per tick: time (s) and every probability.
    pub rows: Vec<(f64, Vec<f64>)>,
}

/// `guider eef --objects OBJECTS.json --tcp TCP.csv [--config C] --out DIR`.
pub fn eef(
    objects: &Path,
    tcp: &Path,
    config: Option<&Path>,
    out: &Path,
) -> Result<EefSummary, CliError> {
    let mut plan = load_plan(config)?;
    let obj_stage = plan
        .objects
        .ok_or_else(|| CliError::Usage(format!("{}: key `readout.objects`: missing; `guider eef` needs the stage whose object belief is the object intent", plan.source.display())))?;
    // The objects come from --objects: perception's object lists are not wired in.
    plan.detach_many_ports(guider_core::PortKind::Detections);
    plan.retain_upstream_of(&[obj_stage]);
    let obj_stage = plan.objects.expect("kept");
    let objs = io::load_objects(objects)?;
    let samples = io::load_tcp(tcp)?;
    let streams = Streams::new(Vec::new(), samples).map_err(|m| input_err(tcp, m))?;
    streams
        .tick_count(plan.dt_ns)
        .map_err(|m| input_err(tcp, m))?;
    let mut pipeline = Pipeline::new(plan);
    pipeline
        .setup(None, Some(&objs))
        .map_err(|e| CliError::Run(e.to_string()))?;
    let ids: Vec<String> = objs.iter().map(|o| o.id.clone()).collect();
    let mut rows = Vec::new();
    let ticks = pipeline.run(&streams, |r, p| -> Result<(), CliError> {
        if r.fired[obj_stage] {
            if let Output::Objects(b) = p.handle(obj_stage).output() {
                rows.push((r.t_ns as f64 / 1e9, b.p.clone()));
            }
        }
        Ok(())
    })?;
    let _ = ticks;
    std::fs::create_dir_all(out).map_err(out_err(out))?;
    let f = out.join("probs.csv");
    // The csv writer quotes ids that hold a comma or a quote.
    let write = || -> Result<(), csv::Error> {
        let mut w = guider_bag::atomic::csv_writer(&f)?;
        w.write_record(std::iter::once("t").chain(ids.iter().map(String::as_str)))?;
        for (t, p) in &rows {
            w.write_record(std::iter::once(t.to_string()).chain(p.iter().map(|v| v.to_string())))?;
        }
        Ok(guider_bag::atomic::finish_csv(w)?)
    };
    write().map_err(|e| CliError::Output(f.clone(), e.to_string()))?;
    let t: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let series: Vec<Vec<f64>> = (0..ids.len())
        .map(|i| rows.iter().map(|r| r.1[i]).collect())
        .collect();
    let png = out.join("probs.png");
    guider_eval::plot::probs_png(
        &png,
        &t,
        &ids,
        &series,
        &[],
        "End-effector probability evolution",
    )
    .map_err(|e| CliError::Output(png.clone(), e.to_string()))?;
    Ok(EefSummary { ids, rows })
}

/// `guider demo --out DIR`: writes the built-in scene to `DIR/inputs` and runs `nav` and `eef`
/// on it with the built-in default config. Returns a short report.
pub fn demo(out: &Path) -> Result<String, CliError> {
    use crate::demo as d;
    let inputs = out.join("inputs");
    std::fs::create_dir_all(&inputs).map_err(out_err(&inputs))?;
    let map = d::write_map(&inputs, "warehouse", &d::warehouse()).map_err(out_err(&inputs))?;
    let goal = d::approach_point([0.0, 0.0], &d::LANDMARKS[0]);
    let odom = d::drive(&[[0.0, 0.0], goal], 0.5, 2.0, 20.0);
    let odom_csv = inputs.join("odom.csv");
    d::write_odom(&odom_csv, &odom).map_err(out_err(&odom_csv))?;
    let objects = inputs.join("objects.json");
    d::write_objects(&objects, &d::table_objects()).map_err(out_err(&objects))?;
    let tcp = d::reach([0.25, 0.0, 0.35], [0.60, 0.0, 0.10], 2.5, 0.5);
    let tcp_csv = inputs.join("tcp.csv");
    d::write_tcp(&tcp_csv, &tcp).map_err(out_err(&tcp_csv))?;

    let n = nav(&map, &odom_csv, None, &out.join("nav"))?;
    let e = eef(&objects, &tcp_csv, None, &out.join("eef"))?;
    let mut s = format!("inputs written to {}\n", inputs.display());
    if let Some((t, x, y, v, _)) = n.peaks.last() {
        s += &format!(
            "nav: {} ticks, {} layer updates; final area-intent peak ({x:.2}, {y:.2}) value {v:.3} at t = {t:.2} s (goal table {} at ({}, {})) -> {}\n",
            n.ticks,
            n.peaks.len(),
            d::LANDMARKS[0].name,
            d::LANDMARKS[0].centre[0],
            d::LANDMARKS[0].centre[1],
            out.join("nav").display()
        );
    }
    if let Some((t, p)) = e.rows.last() {
        let best = (0..p.len()).fold(0, |b, i| if p[i] > p[b] { i } else { b });
        s += &format!(
            "eef: {} ticks; at t = {t:.2} s the predicted object is `{}` (p = {:.3}) -> {}\n",
            e.rows.len(),
            e.ids[best],
            p[best],
            out.join("eef").display()
        );
    }
    Ok(s)
}
