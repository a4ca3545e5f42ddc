//! `guider evaluate TRIALS_DIR [--config C] --out DIR` (issue 5, item 6) and `guider study`
//! (item 7): every trial through GUIDER and the compared baselines, the paper's metrics per
//! phase, and the paper's statistics per task and pooled.
//!
//! Trials run in parallel (rayon); each trial's result depends on that trial only and results
//! are collected in file order, so every output is identical for any thread count.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use std::collections::BTreeMap;

use crate::error::out_err;
use crate::metrics::{LabelSwitch, MetricsConfig, PhaseScores, RtcpReading, StabilityStart};
use crate::replay::{score, write_outputs, Scored};
use crate::shard::{Shard, ShardManifest};
use crate::{ConfigSource, EvalError};

/// One row of `trials.csv`: one method's scores on one phase of one trial, under one label
/// switch.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialRow {
    /// `P1`, `P2`, ...
    pub participant: String,
    /// `T1` ... `T5`.
    pub task: String,
    /// `navigation` or `manipulation`.
    pub phase: &'static str,
    /// `guider`, `boir`, `forecast`, ...
    pub method: String,
    /// When the ground truth switches targets: `cue` or `reaction`.
    pub labels: &'static str,
    /// RTCP (s) under the configured reading.
    pub rtcp_s: f64,
    /// Prediction stability (%) under the configured clock.
    pub stability_pct: f64,
    /// Correct at contact / at the grasp command.
    pub correct_at_end: bool,
    /// Every reading.
    pub scores: PhaseScores,
}

impl TrialRow {
    /// The value of `metric` (`rtcp_s` or `stability_pct`) under `reading` (a
    /// [`RtcpReading`] or [`StabilityStart`] name).
    pub fn value(&self, metric: &str, reading: &str) -> f64 {
        match (metric, reading) {
            ("rtcp_s", "until_end") => self.scores.rtcp_until_end_s,
            ("rtcp_s", _) => self.scores.rtcp_first_hold_s,
            (_, "first_final_target") => self.scores.stability_first_final_target_pct,
            _ => self.scores.stability_first_correct_pct,
        }
    }
}

/// `P12` → 12, for ordering participants numerically.
pub fn participant_number(p: &str) -> u64 {
    p.trim_start_matches('P').parse().unwrap_or(u64::MAX)
}

/// The order of `trials.csv`: participants by number, then task, phase, method and labels.
pub fn trial_order(a: &TrialRow, b: &TrialRow) -> std::cmp::Ordering {
    participant_number(&a.participant)
        .cmp(&participant_number(&b.participant))
        .then(a.participant.cmp(&b.participant))
        .then(a.task.cmp(&b.task))
        .then(a.phase.cmp(b.phase))
        .then(a.method.cmp(&b.method))
        .then(a.labels.cmp(b.labels))
}

/// The trials of a folder: every `*.mcap` file, by name. A folder a guider run was writing
/// (`guider simulate`: its `guider-run.json`) is read only when that run finished.
pub fn trial_files(dir: &Path) -> Result<Vec<PathBuf>, EvalError> {
    guider_bag::output_dir::require_complete(dir)?;
    let rd = std::fs::read_dir(dir).map_err(|e| {
        EvalError::Usage(format!(
            "{}: cannot read the trials folder: {e}",
            dir.display()
        ))
    })?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(EvalError::Usage(format!(
            "{}: no .mcap trial in this folder (expected P<k>_T<n>.mcap, e.g. from `guider simulate`)",
            dir.display()
        )));
    }
    Ok(files)
}

/// The rows of one scored trial (participant and task from the labels, else from the file name
/// `P<k>_T<n>.mcap`), `rtcp_s` and `stability_pct` under `cfg`'s readings.
pub fn trial_rows(
    path: &Path,
    rec_scene: &serde_json::Value,
    scored: &[Scored],
    cfg: &MetricsConfig,
) -> Vec<TrialRow> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let (fp, ft) = stem.split_once('_').unwrap_or((stem.as_str(), ""));
    let participant = rec_scene["participant"]
        .as_u64()
        .map(|k| format!("P{k}"))
        .unwrap_or_else(|| fp.to_string());
    let task = rec_scene["task"]
        .as_str()
        .map(str::to_string)
        .unwrap_or_else(|| ft.to_string());
    scored
        .iter()
        .filter_map(|s| {
            s.scores.as_ref().ok().map(|m| TrialRow {
                participant: participant.clone(),
                task: task.clone(),
                phase: s.phase.name(),
                method: s.method.clone(),
                labels: s.labels.name(),
                rtcp_s: m.rtcp(cfg.rtcp_reading),
                stability_pct: m.stability(cfg.stability_from),
                correct_at_end: m.correct_at_end,
                scores: *m,
            })
        })
        .collect()
}

/// One trial's rows and what of it could not be scored ([`unscored`]).
pub type Scoring = (Vec<TrialRow>, Vec<String>);

/// Refuses two files that are one trial (the same participant and task, from their labels or
/// names): the paired tests would count it twice. `rows[i]` are the rows of `files[i]`.
pub fn distinct_trials(files: &[PathBuf], rows: &[&[TrialRow]]) -> Result<(), EvalError> {
    let mut seen: std::collections::BTreeMap<(&str, &str), &Path> = Default::default();
    for (f, r) in files.iter().zip(rows) {
        let Some(first) = r.first() else { continue };
        if let Some(other) = seen.insert((&first.participant, &first.task), f) {
            return Err(EvalError::Usage(format!(
                "{}: the same trial as {} (participant {}, task {}); each trial may appear once, or the paired tests count it twice",
                f.display(),
                other.display(),
                first.participant,
                first.task
            )));
        }
    }
    Ok(())
}

/// What of one trial could not be scored, one line each (`P1_T2: guider navigation (cue
/// labels): why`): these (method, phase) pairs give no row, so they are left out of every
/// statistic; the commands report them on stderr and in their tables (issue 17: never a
/// silent gap).
pub fn unscored(path: &Path, scored: &[Scored]) -> Vec<String> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    scored
        .iter()
        .filter_map(|s| {
            s.scores.as_ref().err().map(|e| {
                format!(
                    "{stem}: {} {} ({} labels): {e}",
                    s.method,
                    s.phase.name(),
                    s.labels.name()
                )
            })
        })
        .collect()
}

/// The warnings for `unscored` on stderr and the paragraph `table.md` and `ablation.md` end
/// with (empty when every phase was scored).
pub fn report_unscored(unscored: &[String]) -> String {
    if unscored.is_empty() {
        return String::new();
    }
    let mut md = format!(
        "\n**Not scored** ({} method-phase pairs, left out of every statistic above):\n\n",
        unscored.len()
    );
    for u in unscored {
        eprintln!("warning: not scored, left out of the statistics: {u}");
        md += &format!("- {u}\n");
    }
    md
}

/// The header of `trials.csv` (after an optional leading column).
pub const TRIALS_HEADER: &str = "participant,task,phase,method,labels,rtcp_s,stability_pct,correct_at_end,rtcp_first_hold_s,rtcp_until_end_s,stability_first_correct_pct,stability_first_final_target_pct,tied_pct";

/// A row of `trials.csv` as its comma-separated fields (no newline).
pub fn trial_fields(r: &TrialRow) -> String {
    let m = &r.scores;
    format!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{}",
        r.participant,
        r.task,
        r.phase,
        r.method,
        r.labels,
        r.rtcp_s,
        r.stability_pct,
        r.correct_at_end,
        m.rtcp_first_hold_s,
        m.rtcp_until_end_s,
        m.stability_first_correct_pct,
        m.stability_first_final_target_pct,
        m.tied_pct
    )
}

/// Evaluates every trial of `trials` with `config`; writes `out/trials.csv`, `out/summary.csv`,
/// `out/table.md` and, per trial, `out/trials/<name>/` (replay's outputs). Returns the table.
pub fn evaluate(
    source: &ConfigSource,
    trials: &Path,
    config: Option<&Path>,
    out: &Path,
    progress: bool,
) -> Result<String, EvalError> {
    let files = trial_files(trials)?;
    // Fail on a bad config before any work.
    let plan = source.load(config)?;
    let cfg = MetricsConfig::from_plan(&plan)?;
    let all: Vec<usize> = (0..files.len()).collect();
    let results = score_trials(source, &files, &all, config, &cfg, out, progress)?;
    write_evaluation(&files, results, &cfg, out)
}

/// `guider evaluate --shard K/N`: the trials of shard K (every N-th file by name, from the
/// K-th: [`crate::shard`]) replayed and scored into `out/trials/<name>/`, their rows in
/// `out/part.json` and the study's manifest in `out/shard.json`, for `guider merge`.
pub fn evaluate_shard(
    source: &ConfigSource,
    trials: &Path,
    config: Option<&Path>,
    out: &Path,
    progress: bool,
    shard: Shard,
) -> Result<String, EvalError> {
    let files = trial_files(trials)?;
    let plan = source.load(config)?;
    let cfg = MetricsConfig::from_plan(&plan)?;
    let mut inputs = BTreeMap::new();
    for f in &files {
        inputs.insert(unit_name(f), crate::shard::file_hash(f)?);
    }
    let manifest = ShardManifest::new(
        "evaluate",
        shard,
        evaluate_settings(trials, config),
        [("config".to_string(), crate::shard::plan_hash(&plan))].into(),
        inputs,
        files.iter().map(|f| unit_name(f)).collect(),
    );
    let mine = shard.select(files.len());
    let results = score_trials(source, &files, &mine, config, &cfg, out, progress)?;
    let units: Vec<PartUnit> = mine
        .iter()
        .zip(results)
        .map(|(&i, (rows, unscored))| PartUnit {
            unit: unit_name(&files[i]),
            rows: rows.iter().map(trial_fields).collect(),
            unscored,
        })
        .collect();
    write_part(out, &units)?;
    crate::shard::write_manifest(out, &manifest)?;
    Ok(format!(
        "shard {shard}: {} of {} trials; merge the {} parts with `guider merge`\n",
        units.len(),
        files.len(),
        shard.n
    ))
}

/// `guider merge` of `evaluate` parts: every trial's rows from its part, in file order, then
/// the files one `guider evaluate` writes, byte for byte: `trials.csv`, `summary.csv`,
/// `table.md` and the parts' `trials/<name>/` folders.
pub fn merge_evaluation(
    source: &ConfigSource,
    parts: &[(PathBuf, ShardManifest)],
    out: &Path,
) -> Result<String, EvalError> {
    let m = &parts[0].1;
    let trials = PathBuf::from(setting(m, "trials")?);
    let config = match setting(m, "config")? {
        "built-in" => None,
        p => Some(PathBuf::from(p)),
    };
    let plan = source.load(config.as_deref())?;
    check_plan_hash(m, "config", &plan)?;
    let cfg = MetricsConfig::from_plan(&plan)?;
    let by_unit = read_part_units(parts)?;
    let files: Vec<PathBuf> = m.units.iter().map(|u| trials.join(u)).collect();
    let mut results = Vec::with_capacity(files.len());
    for u in &m.units {
        let unit = by_unit
            .get(u.as_str())
            .ok_or_else(|| EvalError::Usage(format!("trial {u}: in no part's part.json")))?;
        let rows = unit
            .rows
            .iter()
            .map(|r| parse_trial_fields(r))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| EvalError::Usage(format!("trial {u}: bad row in part.json: {e}")))?;
        results.push((rows, unit.unscored.clone()));
    }
    for (p, _) in parts {
        let from = p.join("trials");
        for f in crate::shard::files_under(&from)? {
            crate::shard::link_or_copy(&from.join(&f), &out.join("trials").join(&f))?;
        }
    }
    write_evaluation(&files, results, &cfg, out)
}

/// The settings an `evaluate` shard records: the trials folder and the config, as given.
fn evaluate_settings(trials: &Path, config: Option<&Path>) -> BTreeMap<String, String> {
    [
        ("trials".to_string(), trials.display().to_string()),
        (
            "config".to_string(),
            config.map_or("built-in".to_string(), |c| c.display().to_string()),
        ),
    ]
    .into()
}

/// A setting of a shard manifest.
pub(crate) fn setting<'a>(m: &'a ShardManifest, key: &str) -> Result<&'a str, EvalError> {
    m.settings
        .get(key)
        .map(String::as_str)
        .ok_or_else(|| EvalError::Usage(format!("shard manifest: no setting `{key}`")))
}

/// Refuses a merge whose config changed since the shards ran.
pub(crate) fn check_plan_hash(
    m: &ShardManifest,
    name: &str,
    plan: &guider_core::Plan,
) -> Result<(), EvalError> {
    let now = crate::shard::plan_hash(plan);
    match m.configs.get(name) {
        Some(h) if *h == now => Ok(()),
        Some(h) => Err(EvalError::Usage(format!(
            "{}: config `{name}` changed since the shards ran (plan hash {now}, the parts' {h}); run the shards again",
            plan.source.display()
        ))),
        None => Err(EvalError::Usage(format!(
            "shard manifest: no hash of config `{name}`"
        ))),
    }
}

/// A unit's name in a manifest: its file name.
pub(crate) fn unit_name(f: &Path) -> String {
    f.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// One unit's results in a part's `part.json`: its rows as `trials.csv` writes them (the
/// fields round-trip exactly: Rust prints the shortest text that parses back to the same
/// `f64`) and what of it could not be scored.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartUnit {
    /// The unit's name (a trial file, or `variant|file` for an ablation).
    pub unit: String,
    /// Its rows, as [`trial_fields`] writes them.
    pub rows: Vec<String>,
    /// Its unscorable phases ([`unscored`]).
    pub unscored: Vec<String>,
}

/// The name of a part's results file.
pub const PART_FILE: &str = "part.json";

/// Writes a part's units.
pub(crate) fn write_part(out: &Path, units: &[PartUnit]) -> Result<(), EvalError> {
    let f = out.join(PART_FILE);
    let mut text = serde_json::to_string_pretty(units).expect("part units serialise");
    text.push('\n');
    guider_bag::atomic::write(&f, text).map_err(out_err(&f))
}

/// Every unit of every part, by name; a unit in two parts is an error.
pub(crate) fn read_part_units(
    parts: &[(PathBuf, ShardManifest)],
) -> Result<BTreeMap<String, PartUnit>, EvalError> {
    let mut by_unit = BTreeMap::new();
    for (p, m) in parts {
        let f = p.join(PART_FILE);
        let text = std::fs::read_to_string(&f)
            .map_err(|e| EvalError::Usage(format!("{}: cannot read: {e}", f.display())))?;
        let units: Vec<PartUnit> = serde_json::from_str(&text)
            .map_err(|e| EvalError::Usage(format!("{}: bad part: {e}", f.display())))?;
        let listed: Vec<&String> = units.iter().map(|u| &u.unit).collect();
        if listed != m.mine.iter().collect::<Vec<_>>() {
            return Err(EvalError::Usage(format!(
                "{}: holds other units than its shard.json lists",
                f.display()
            )));
        }
        for u in units {
            if by_unit.contains_key(&u.unit) {
                return Err(EvalError::Usage(format!(
                    "{}: unit {} is in two parts",
                    f.display(),
                    u.unit
                )));
            }
            by_unit.insert(u.unit.clone(), u);
        }
    }
    Ok(by_unit)
}

/// Replays and scores `files[i]` for each `i` of `which` (in parallel), writing each trial's
/// replay outputs into `out/trials/<name>/`; the results in the order of `which`.
fn score_trials(
    source: &ConfigSource,
    files: &[PathBuf],
    which: &[usize],
    config: Option<&Path>,
    cfg: &MetricsConfig,
    out: &Path,
    progress: bool,
) -> Result<Vec<Scoring>, EvalError> {
    std::fs::create_dir_all(out.join("trials")).map_err(out_err(out))?;
    let bar = crate::progress::progress_bar(which.len(), "evaluate", "trials", progress);
    let results: Vec<Result<Scoring, EvalError>> = which
        .par_iter()
        .map(|&i| {
            let f = &files[i];
            let plan = source.load(config)?;
            let rec = crate::replay::read_trial(f, &plan)?;
            // `evaluate` scores against the ground truth; without it every phase is unscorable
            // and the first stage that needs the scene (BOIR's goals) would be blamed.
            if rec.scene().is_none() {
                let topic = guider_bag::recording::InputSettings::from_plan(&plan)?
                    .topics
                    .labels;
                return Err(EvalError::Usage(format!(
                    "{}: no ground-truth labels (no scene message on {topic}); `evaluate` scores against them; replay an unlabelled recording with `guider replay`",
                    f.display()
                )));
            }
            let r = crate::replay::replay_plan(&rec, plan, f)?;
            let stem = f
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            write_outputs(&r, &out.join("trials").join(&stem), cfg)?;
            let scored = score(&r, cfg);
            let scene = r
                .recording
                .scene()
                .cloned()
                .unwrap_or(serde_json::Value::Null);
            bar.inc(1);
            Ok((trial_rows(f, &scene, &scored, cfg), unscored(f, &scored)))
        })
        .collect();
    bar.finish_and_clear();
    results.into_iter().collect()
}

/// Writes `out/trials.csv`, `out/summary.csv` and `out/table.md` from every trial's results
/// (`results[i]` of `files[i]`); returns the table.
pub fn write_evaluation(
    files: &[PathBuf],
    results: Vec<Scoring>,
    cfg: &MetricsConfig,
    out: &Path,
) -> Result<String, EvalError> {
    let per_file: Vec<&[TrialRow]> = results.iter().map(|(r, _)| r.as_slice()).collect();
    distinct_trials(files, &per_file)?;
    let mut rows = Vec::new();
    let mut skipped = Vec::new();
    for (r, u) in results {
        rows.extend(r);
        skipped.extend(u);
    }
    rows.sort_by(trial_order);
    let mut csv = format!("{TRIALS_HEADER}\n");
    for r in &rows {
        csv += &format!("{}\n", trial_fields(r));
    }
    let f = out.join("trials.csv");
    guider_bag::atomic::write(&f, csv).map_err(out_err(&f))?;
    let summary = summarise(&rows, cfg);
    let mut csv = format!("{SUMMARY_HEADER}\n");
    for s in &summary {
        csv += &format!("{}\n", summary_fields(s));
    }
    let f = out.join("summary.csv");
    guider_bag::atomic::write(&f, csv).map_err(out_err(&f))?;
    let table = table_md(&summary, &rows, cfg) + &report_unscored(&skipped);
    let f = out.join("table.md");
    guider_bag::atomic::write(&f, &table).map_err(out_err(&f))?;
    Ok(table)
}

/// Parses a `trials.csv` row ([`trial_fields`]) back into its [`TrialRow`].
///
/// # Errors
/// The field that does not parse.
pub fn parse_trial_fields(line: &str) -> Result<TrialRow, String> {
    let f: Vec<&str> = line.split(',').collect();
    if f.len() != 13 {
        return Err(format!("{} fields; expected 13 ({TRIALS_HEADER})", f.len()));
    }
    let num = |i: usize| -> Result<f64, String> {
        f[i].parse()
            .map_err(|_| format!("field {}: {:?} is not a number", i + 1, f[i]))
    };
    let flag = |i: usize| -> Result<bool, String> {
        f[i].parse()
            .map_err(|_| format!("field {}: {:?} is not true or false", i + 1, f[i]))
    };
    let phase = match f[2] {
        "navigation" => "navigation",
        "manipulation" => "manipulation",
        p => return Err(format!("phase {p:?}")),
    };
    let labels = LabelSwitch::ALL
        .iter()
        .map(|l| l.name())
        .find(|n| *n == f[4])
        .ok_or_else(|| format!("labels {:?}", f[4]))?;
    Ok(TrialRow {
        participant: f[0].to_string(),
        task: f[1].to_string(),
        phase,
        method: f[3].to_string(),
        labels,
        rtcp_s: num(5)?,
        stability_pct: num(6)?,
        correct_at_end: flag(7)?,
        scores: PhaseScores {
            rtcp_first_hold_s: num(8)?,
            rtcp_until_end_s: num(9)?,
            stability_first_correct_pct: num(10)?,
            stability_first_final_target_pct: num(11)?,
            correct_at_end: flag(7)?,
            tied_pct: num(12)?,
        },
    })
}

/// The header of `summary.csv`.
pub const SUMMARY_HEADER: &str =
    "task,phase,metric,reading,labels,method_a,method_b,median_a,mad_a,median_b,mad_b,n,p2,p1,r_bs";

/// A row of `summary.csv` as its comma-separated fields (no newline); an absent statistic is
/// an empty field.
pub fn summary_fields(s: &SummaryRow) -> String {
    let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    format!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        s.task,
        s.phase,
        s.metric,
        s.reading,
        s.labels,
        s.method_a,
        s.method_b,
        s.a.median,
        s.a.mad,
        s.b.median,
        s.b.mad,
        s.n,
        opt(s.p2),
        opt(s.p1),
        opt(s.r_bs)
    )
}

/// One row of `summary.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryRow {
    /// A task or `pooled`.
    pub task: String,
    /// The phase.
    pub phase: &'static str,
    /// `rtcp_s` or `stability_pct`.
    pub metric: &'static str,
    /// The metric's reading: `first_hold` / `until_end` (RTCP), `first_correct` /
    /// `first_final_target` (stability).
    pub reading: &'static str,
    /// When the ground truth switches targets: `cue` or `reaction`.
    pub labels: &'static str,
    /// `guider`.
    pub method_a: String,
    /// The baseline.
    pub method_b: String,
    /// Median ± MAD of method a.
    pub a: crate::stats::MedianMad,
    /// Median ± MAD of method b.
    pub b: crate::stats::MedianMad,
    /// Pairs (trials scored by both).
    pub n: usize,
    /// Two-tailed exact p (None when every difference is zero).
    pub p2: Option<f64>,
    /// One-tailed exact p, GUIDER greater.
    pub p1: Option<f64>,
    /// Matched-pairs rank-biserial correlation.
    pub r_bs: Option<f64>,
}

impl SummaryRow {
    /// Whether the row is under the configured readings and label switch.
    pub fn is_configured(&self, cfg: &MetricsConfig) -> bool {
        self.labels == cfg.label_switch.name()
            && (self.reading == cfg.rtcp_reading.name()
                || self.reading == cfg.stability_from.name())
    }
}

/// The readings of a metric, the configured one first.
fn readings_of(metric: &str, cfg: &MetricsConfig) -> [&'static str; 2] {
    if metric == "rtcp_s" {
        let [a, b] = RtcpReading::ALL.map(RtcpReading::name);
        if cfg.rtcp_reading.name() == a {
            [a, b]
        } else {
            [b, a]
        }
    } else {
        let [a, b] = StabilityStart::ALL.map(StabilityStart::name);
        if cfg.stability_from.name() == a {
            [a, b]
        } else {
            [b, a]
        }
    }
}

/// The label switches, the configured one first.
fn labels_in_order(cfg: &MetricsConfig) -> [&'static str; 2] {
    let [a, b] = LabelSwitch::ALL.map(LabelSwitch::name);
    if cfg.label_switch.name() == a {
        [a, b]
    } else {
        [b, a]
    }
}

/// Per task and pooled, per phase, per label switch, metric and reading (the configured ones
/// first): GUIDER against each other method of that phase, paired by (participant, task); then
/// each of GUIDER's alternative readouts (`guider@…` methods) against the baselines.
pub fn summarise(rows: &[TrialRow], cfg: &MetricsConfig) -> Vec<SummaryRow> {
    let mut out = summarise_against(rows, "guider", cfg);
    let mut readings: Vec<&str> = rows
        .iter()
        .map(|r| r.method.as_str())
        .filter(|m| is_guider_reading(m))
        .collect();
    readings.sort();
    readings.dedup();
    for m in readings {
        out.extend(
            summarise_against(rows, m, cfg)
                .into_iter()
                .filter(|s| !is_guider_reading(&s.method_b) && s.method_b != "guider"),
        );
    }
    out
}

/// A method that is one of GUIDER's alternative readouts (`guider@contains`, …).
pub fn is_guider_reading(method: &str) -> bool {
    method.starts_with("guider@")
}

/// The metric's values under a reading of the pairs (same participant and task) of two row
/// sets, in `a` order.
pub fn paired_values(
    a: &[&TrialRow],
    b: &[&TrialRow],
    metric: &str,
    reading: &str,
) -> (Vec<f64>, Vec<f64>) {
    let mut xa = Vec::new();
    let mut xb = Vec::new();
    for ra in a {
        if let Some(rb) = b
            .iter()
            .find(|rb| rb.participant == ra.participant && rb.task == ra.task)
        {
            xa.push(ra.value(metric, reading));
            xb.push(rb.value(metric, reading));
        }
    }
    (xa, xb)
}

/// Like [`summarise`] with `method_a` in GUIDER's place: every other method of a phase is
/// compared with it.
pub fn summarise_against(
    rows: &[TrialRow],
    method_a: &str,
    cfg: &MetricsConfig,
) -> Vec<SummaryRow> {
    let mut tasks: Vec<String> = rows.iter().map(|r| r.task.clone()).collect();
    tasks.sort();
    tasks.dedup();
    tasks.push("pooled".into());
    let mut out = Vec::new();
    for labels in labels_in_order(cfg) {
        for task in &tasks {
            for phase in ["navigation", "manipulation"] {
                let of = |m: &str| -> Vec<&TrialRow> {
                    rows.iter()
                        .filter(|r| {
                            r.phase == phase
                                && r.labels == labels
                                && r.method == m
                                && (task == "pooled" || &r.task == task)
                        })
                        .collect()
                };
                let mut others: Vec<String> = rows
                    .iter()
                    .filter(|r| r.phase == phase && r.method != method_a)
                    .map(|r| r.method.clone())
                    .collect();
                others.sort();
                others.dedup();
                let a_rows = of(method_a);
                for other in &others {
                    let b_rows = of(other);
                    for metric in ["rtcp_s", "stability_pct"] {
                        for reading in readings_of(metric, cfg) {
                            let (a, b) = paired_values(&a_rows, &b_rows, metric, reading);
                            if a.is_empty() {
                                continue;
                            }
                            let (ma, mb) = match (
                                crate::stats::median_mad(&a),
                                crate::stats::median_mad(&b),
                            ) {
                                (Ok(x), Ok(y)) => (x, y),
                                _ => continue,
                            };
                            let test = crate::stats::wilcoxon_signed_rank(&a, &b).ok().flatten();
                            out.push(SummaryRow {
                                task: task.clone(),
                                phase,
                                metric,
                                reading,
                                labels,
                                method_a: method_a.into(),
                                method_b: other.clone(),
                                a: ma,
                                b: mb,
                                n: a.len(),
                                p2: test.as_ref().map(|t| t.p2),
                                p1: test.as_ref().map(|t| t.p1),
                                r_bs: test.as_ref().map(|t| t.r_bs),
                            });
                        }
                    }
                }
            }
        }
    }
    out
}

/// One table of `table.md`: per task and compared method, RTCP and stability of `method_a`
/// against `method_b` under one RTCP reading, one stability clock and one label switch.
fn table_block(
    summary: &[SummaryRow],
    phase: &str,
    method_a: &str,
    keep_b: impl Fn(&str) -> bool,
    (rtcp, stab, labels): (&str, &str, &str),
) -> String {
    let rs: Vec<&SummaryRow> = summary
        .iter()
        .filter(|r| {
            r.phase == phase && r.labels == labels && r.method_a == method_a && keep_b(&r.method_b)
        })
        .collect();
    let mut keys: Vec<(String, String)> = rs
        .iter()
        .map(|r| (r.task.clone(), r.method_b.clone()))
        .collect();
    keys.dedup();
    let mut s = String::new();
    for (task, b) in keys {
        let get = |metric: &str, reading: &str| {
            rs.iter().find(|r| {
                r.task == task && r.method_b == b && r.metric == metric && r.reading == reading
            })
        };
        let cell = |r: Option<&&SummaryRow>| {
            r.map(|r| {
                (
                    format!("{:.1} ± {:.1}", r.a.median, r.a.mad),
                    format!("{:.1} ± {:.1}", r.b.median, r.b.mad),
                    match (r.p2, r.p1, r.r_bs) {
                        (Some(p2), Some(p1), Some(rb)) => format!("{p2:.3} / {p1:.3} / {rb:+.2}"),
                        _ => "–".into(),
                    },
                    r.n,
                )
            })
        };
        let (Some(rt), Some(st)) = (cell(get("rtcp_s", rtcp)), cell(get("stability_pct", stab)))
        else {
            continue;
        };
        s += &format!(
            "| {task} | {b} | {} | {} | {} | {} | {} | {} | {} |\n",
            rt.3, rt.0, rt.1, rt.2, st.0, st.1, st.2
        );
    }
    if s.is_empty() {
        return s;
    }
    let a = if method_a == "guider" {
        "GUIDER"
    } else {
        method_a
    };
    format!(
        "| task | baseline | n | RTCP {a} | RTCP baseline | p₂ / p₁ / r | stability {a} | stability baseline | p₂ / p₁ / r |\n|---|---|---|---|---|---|---|---|---|\n{s}"
    )
}

/// The median of the tied share over a method's rows of a phase (under the configured labels).
fn tied_line(rows: &[TrialRow], phase: &str, labels: &str) -> String {
    let mut methods: Vec<&str> = rows
        .iter()
        .filter(|r| r.phase == phase && r.labels == labels)
        .map(|r| r.method.as_str())
        .collect();
    methods.sort();
    methods.dedup();
    let parts: Vec<String> = methods
        .iter()
        .map(|m| {
            let all: Vec<&TrialRow> = rows
                .iter()
                .filter(|r| r.phase == phase && r.labels == labels && r.method == *m)
                .collect();
            let ok = all.iter().filter(|r| r.correct_at_end).count();
            let tied: Vec<f64> = all.iter().map(|r| r.scores.tied_pct).collect();
            let med = crate::stats::median_mad(&tied)
                .map(|x| x.median)
                .unwrap_or(0.0);
            format!("{m} {ok}/{} (tied {med:.1} %)", all.len())
        })
        .collect();
    parts.join(", ")
}

fn table_md(summary: &[SummaryRow], rows: &[TrialRow], cfg: &MetricsConfig) -> String {
    let mut s = String::from(
        "# Paired intent prediction results\n\nMedian ± MAD over participants; exact paired Wilcoxon signed-rank test (p₂ two-tailed, p₁ one-tailed with GUIDER greater, honest), matched-pairs rank-biserial r (positive: GUIDER greater); \"–\" where every difference is zero. RTCP in s (higher is earlier), stability in %. A tie for a method's maximum is no prediction (scored wrong); \"tied\" is the median share of the phase it lasted.\n\n",
    );
    let [l0, l1] = labels_in_order(cfg);
    let [r0, r1] = readings_of("rtcp_s", cfg);
    let [s0, s1] = readings_of("stability_pct", cfg);
    let has = |labels: &str| rows.iter().any(|r| r.labels == labels);
    for phase in ["navigation", "manipulation"] {
        if !summary.iter().any(|r| r.phase == phase) {
            continue;
        }
        let title = if phase == "navigation" {
            "Navigation"
        } else {
            "Manipulation"
        };
        let baseline = |b: &str| !is_guider_reading(b);
        s += &format!(
            "## {title}\n\nRTCP `{r0}`, stability `{s0}`, labels switching at the {l0} (the configured readings).\n\n"
        );
        s += &table_block(summary, phase, "guider", baseline, (r0, s0, l0));
        s += &format!(
            "\nCorrect at the end of the phase: {}\n\n",
            tied_line(rows, phase, l0)
        );
        // GUIDER's alternative area readouts against the baselines.
        let mut readings: Vec<&str> = rows
            .iter()
            .filter(|r| r.phase == phase && is_guider_reading(&r.method))
            .map(|r| r.method.as_str())
            .collect();
        readings.sort();
        readings.dedup();
        for m in readings {
            s += &format!("### `{m}` (another readout of GUIDER's belief)\n\n");
            s += &table_block(
                summary,
                phase,
                m,
                |b| b != "guider" && baseline(b),
                (r0, s0, l0),
            );
            s.push('\n');
        }
        // The other readings beneath.
        let mut others = vec![(r1, s1, l0)];
        if has(l1) {
            others.push((r0, s0, l1));
            others.push((r1, s1, l1));
        }
        for (r, st, l) in others {
            s += &format!(
                "### Other reading: RTCP `{r}`, stability `{st}`, labels switching at the {l}\n\n"
            );
            s += &table_block(summary, phase, "guider", baseline, (r, st, l));
            s.push('\n');
        }
    }
    s
}
