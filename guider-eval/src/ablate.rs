//! `guider ablate --base BASE.toml VARIANT.toml... --trials DIR --out DIR` (issue 6, items 1, 3
//! and 7): every variant of a base config over the same trials, each variant's GUIDER paired with
//! the base's per trial.
//!
//! A variant is a config file that `extends` the base and changes a few keys or disables a stage;
//! a key written `{ sweep = [...] }` makes one variant per value ([`guider_core::load_variants`]).
//!
//! # Work shared between variants
//!
//! * Each trial is read once per distinct `[input]` section (usually once).
//! * Perception runs once per trial for each distinct perception: the signature of the object-list
//!   stage ([`guider_core::Plan::signature`]: plugins, parameters, triggers and wiring of it and
//!   everything upstream). Every variant with that signature takes the recorded object lists
//!   ([`guider_core::Plan::replace_with_recorded`]) instead of recomputing them.
//! * Only the readouts (area and object intent) and their upstream run: the compared baselines
//!   of `[readout.compare]` do not enter an ablation.
//!
//! Jobs run in parallel (rayon) and are collected in a fixed order; the bootstrap intervals are
//! seeded from `--seed` and the row's names, so every output is identical for any thread count.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use guider_core::perception::Detections;
use guider_core::Plan;
use rayon::prelude::*;

use crate::error::out_err;
use crate::evaluate::{
    check_plan_hash, paired_values, parse_trial_fields, read_part_units, setting,
    summarise_against, trial_fields, trial_rows, unit_name, write_part, PartUnit, Scoring,
    TrialRow,
};
use crate::replay::{record_detections, replay_plan, score};
use crate::shard::{Shard, ShardManifest};
use crate::stats::{bootstrap_median_difference, BootstrapConfig};
use crate::{ConfigSource, EvalError};
use guider_bag::recording::{read_recording, InputSettings, Recording};

/// The arguments of `guider ablate`.
#[derive(Debug, Clone)]
pub struct AblateArgs<'a> {
    /// The base config.
    pub base: &'a Path,
    /// The variant files.
    pub variants: &'a [PathBuf],
    /// The folder of `*.mcap` trials.
    pub trials: &'a Path,
    /// The output folder.
    pub out: &'a Path,
    /// Seed of the bootstrap intervals.
    pub seed: u64,
    /// Show a progress bar.
    pub progress: bool,
}

/// One row of `ablation.csv`: a summary row of a variant against the base, with the bootstrap
/// interval of the median paired difference (variant − base).
#[derive(Debug, Clone, PartialEq)]
pub struct AblationRow {
    /// The variant's name.
    pub variant: String,
    /// The summary row (method_a `guider` = the variant's, method_b `base` = the base's).
    pub summary: crate::evaluate::SummaryRow,
    /// The 95 % bootstrap interval of median(variant − base), when there are pairs.
    pub ci: Option<crate::stats::BootstrapInterval>,
}

/// The name the base's GUIDER has in the results.
pub const BASE: &str = "base";

struct Arm {
    name: String,
    /// The plan as loaded; each job builds a fresh copy (stages are `Send`, not `Sync`).
    plan: std::sync::Mutex<Plan>,
    /// How its trials are read.
    input: InputSettings,
    /// `[input]` as text: which reading of the trials it needs.
    input_key: String,
    /// The object-list stage's signature, when the plan perceives.
    perception_key: Option<String>,
}

fn arm(name: String, mut plan: Plan) -> Result<Arm, EvalError> {
    if plan.area.is_none() {
        return Err(EvalError::Usage(format!(
            "{}: key `readout.area`: missing; an ablation needs the area intent",
            plan.source.display()
        )));
    }
    plan.compare.clear();
    let roots = plan.readout_stages();
    plan.retain_upstream_of(&roots);
    Ok(Arm {
        input: InputSettings::from_plan(&plan)?,
        input_key: toml::Value::Table(plan.input.table.clone()).to_string(),
        perception_key: plan.detections.map(|i| plan.signature(i)),
        name,
        plan: std::sync::Mutex::new(plan),
    })
}

/// A fresh copy of an arm's plan for one job.
fn fresh(a: &Arm) -> Result<Plan, EvalError> {
    let plan = a
        .plan
        .lock()
        .map_err(|_| EvalError::Run("a worker failed while holding a plan".into()))?;
    Ok(plan.fresh()?)
}

/// Runs the ablation; writes `out/ablation.csv`, `out/ablation.md`, `out/ablation.png` and
/// `out/trials.csv` (every arm's per-trial metrics). Returns the Markdown table.
pub fn ablate(source: &ConfigSource, args: &AblateArgs<'_>) -> Result<String, EvalError> {
    let a = Ablation::prepare(source, args.base, args.variants, args.trials)?;
    std::fs::create_dir_all(args.out).map_err(out_err(args.out))?;
    let all: Vec<usize> = (0..a.jobs.len()).collect();
    let rows = a.run_jobs(&all, args.progress)?;
    a.write(args.out, args.seed, rows)
}

/// `guider ablate --shard K/N`: the (config, trial) pairs of shard K ([`crate::shard`]; the
/// pairs listed config by config, base first, each over the trials by name), their rows in
/// `out/part.json` and the study's manifest in `out/shard.json`, for `guider merge`.
pub fn ablate_shard(
    source: &ConfigSource,
    args: &AblateArgs<'_>,
    shard: Shard,
) -> Result<String, EvalError> {
    let a = Ablation::prepare(source, args.base, args.variants, args.trials)?;
    std::fs::create_dir_all(args.out).map_err(out_err(args.out))?;
    let mut inputs = BTreeMap::new();
    for f in &a.files {
        inputs.insert(unit_name(f), crate::shard::file_hash(f)?);
    }
    let mut configs = BTreeMap::new();
    for arm in &a.arms {
        configs.insert(arm.name.clone(), crate::shard::plan_hash(&fresh(arm)?));
    }
    let manifest = ShardManifest::new(
        "ablate",
        shard,
        ablate_settings(args),
        configs,
        inputs,
        a.unit_names(),
    );
    let mine = shard.select(a.jobs.len());
    let rows = a.run_jobs(&mine, args.progress)?;
    let names = a.unit_names();
    let units: Vec<PartUnit> = mine
        .iter()
        .zip(rows)
        .map(|(&j, (rows, unscored))| PartUnit {
            unit: names[j].clone(),
            // The method column is the arm's name, which may hold commas (a swept list): the
            // part keeps GUIDER's name and the merge puts the arm's back from the unit.
            rows: rows
                .iter()
                .map(|r| {
                    let mut g = r.clone();
                    g.method = "guider".into();
                    trial_fields(&g)
                })
                .collect(),
            unscored,
        })
        .collect();
    write_part(args.out, &units)?;
    crate::shard::write_manifest(args.out, &manifest)?;
    Ok(format!(
        "shard {shard}: {} of {} (config, trial) pairs; merge the {} parts with `guider merge`\n",
        units.len(),
        a.jobs.len(),
        shard.n
    ))
}

/// `guider merge` of `ablate` parts: the configs loaded again from the paths the parts name
/// (and refused when their plans changed), every pair's rows from its part, then the files one
/// `guider ablate` writes, byte for byte.
pub fn merge_ablation(
    source: &ConfigSource,
    parts: &[(PathBuf, ShardManifest)],
    out: &Path,
) -> Result<String, EvalError> {
    let m = &parts[0].1;
    let base = PathBuf::from(setting(m, "base")?);
    let variants: Vec<PathBuf> = setting(m, "variants")?
        .split('\n')
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
        .collect();
    let trials = PathBuf::from(setting(m, "trials")?);
    let seed: u64 = setting(m, "seed")?
        .parse()
        .map_err(|_| EvalError::Usage("shard manifest: setting `seed` is not a number".into()))?;
    let a = Ablation::prepare(source, &base, &variants, &trials)?;
    for arm in &a.arms {
        check_plan_hash(m, &arm.name, &fresh(arm)?)?;
    }
    if a.unit_names() != m.units {
        return Err(EvalError::Usage(format!(
            "{}: the trials or variants differ from the ones the shards ran",
            trials.display()
        )));
    }
    let by_unit = read_part_units(parts)?;
    let names = a.unit_names();
    let mut rows = Vec::with_capacity(a.jobs.len());
    for (j, &(k, _)) in a.jobs.iter().enumerate() {
        let u = &names[j];
        let unit = by_unit
            .get(u.as_str())
            .ok_or_else(|| EvalError::Usage(format!("pair {u}: in no part's part.json")))?;
        let mut r = unit
            .rows
            .iter()
            .map(|r| parse_trial_fields(r))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| EvalError::Usage(format!("pair {u}: bad row in part.json: {e}")))?;
        for row in &mut r {
            row.method = a.arms[k].name.clone();
        }
        rows.push((r, unit.unscored.clone()));
    }
    std::fs::create_dir_all(out).map_err(out_err(out))?;
    a.write(out, seed, rows)
}

/// The settings an `ablate` shard records: the base, the variants (one per line), the trials
/// folder and the bootstrap seed, as given.
fn ablate_settings(args: &AblateArgs<'_>) -> BTreeMap<String, String> {
    let variants: Vec<String> = args
        .variants
        .iter()
        .map(|v| v.display().to_string())
        .collect();
    [
        ("base", args.base.display().to_string()),
        ("variants", variants.join("\n")),
        ("trials", args.trials.display().to_string()),
        ("seed", args.seed.to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// An ablation ready to run: its arms (the base first), trials, metrics reading, and which
/// reads and perceptions the arms share.
struct Ablation {
    arms: Vec<Arm>,
    files: Vec<PathBuf>,
    cfg: crate::metrics::MetricsConfig,
    /// Each distinct `[input]` and the first arm with it.
    inputs: BTreeMap<String, usize>,
    /// Each distinct perception signature and the first arm with it.
    perceptions: BTreeMap<String, usize>,
    /// Every (arm, trial) pair, arm by arm.
    jobs: Vec<(usize, usize)>,
}

impl Ablation {
    /// Loads (and so checks) every config before any work.
    fn prepare(
        source: &ConfigSource,
        base: &Path,
        variants: &[PathBuf],
        trials: &Path,
    ) -> Result<Self, EvalError> {
        let files = crate::evaluate::trial_files(trials)?;
        let reg = source.registry;
        let mut arms = vec![arm(BASE.into(), guider_core::load_config(base, reg)?)?];
        if variants.is_empty() {
            return Err(EvalError::Usage(
                "no variant file given: expected `guider ablate --base BASE.toml VARIANT.toml...`"
                    .into(),
            ));
        }
        for v in variants {
            for var in guider_core::load_variants(v, reg)? {
                if arms.iter().any(|a| a.name == var.name) {
                    return Err(EvalError::Usage(format!(
                        "{}: variant name `{}` is used twice (variants are named after their file's stem)",
                        v.display(),
                        var.name
                    )));
                }
                arms.push(arm(var.name, var.plan)?);
            }
        }
        // One reading of the metrics for every arm: the base's `[metrics]`.
        let cfg = crate::metrics::MetricsConfig::from_plan(&fresh(&arms[0])?)?;
        for a in &arms[1..] {
            let plan = fresh(a)?;
            if crate::metrics::MetricsConfig::from_plan(&plan)? != cfg {
                return Err(EvalError::Usage(format!(
                    "{}: key `metrics`: differs from the base's; every arm of an ablation is scored with the base config's [metrics]",
                    plan.source.display()
                )));
            }
        }
        let mut inputs = BTreeMap::new();
        let mut perceptions = BTreeMap::new();
        for (k, a) in arms.iter().enumerate() {
            inputs.entry(a.input_key.clone()).or_insert(k);
            if let Some(p) = &a.perception_key {
                perceptions.entry(p.clone()).or_insert(k);
            }
        }
        let jobs = (0..arms.len())
            .flat_map(|k| (0..files.len()).map(move |t| (k, t)))
            .collect();
        Ok(Self {
            arms,
            files,
            cfg,
            inputs,
            perceptions,
            jobs,
        })
    }

    /// Each job's unit name in a shard manifest: `arm|file`.
    fn unit_names(&self) -> Vec<String> {
        self.jobs
            .iter()
            .map(|&(k, t)| format!("{}|{}", self.arms[k].name, unit_name(&self.files[t])))
            .collect()
    }

    /// Runs the jobs `which` (indices into `jobs`), trial by trial so that memory holds only
    /// the trials being worked on (issue 18, item 2): each trial is read once per distinct
    /// `[input]` its jobs need, perceived once per distinct perception, replayed under each of
    /// its jobs' arms, and dropped. Returns each job's rows in the order of `which`.
    fn run_jobs(&self, which: &[usize], progress: bool) -> Result<Vec<Scoring>, EvalError> {
        let mut by_trial: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        for &j in which {
            by_trial.entry(self.jobs[j].1).or_default().push(j);
        }
        let groups: Vec<(usize, Vec<usize>)> = by_trial.into_iter().collect();
        // What each trial needs: the arms whose recordings and perceptions it reads.
        let needs = |js: &[usize]| -> (Vec<usize>, Vec<usize>) {
            let mut percs: Vec<usize> = js
                .iter()
                .filter_map(|&j| {
                    let k = self.jobs[j].0;
                    self.arms[k]
                        .perception_key
                        .as_ref()
                        .map(|p| self.perceptions[p])
                })
                .collect();
            percs.sort_unstable();
            percs.dedup();
            let mut reads: Vec<usize> = js
                .iter()
                .map(|&j| self.jobs[j].0)
                .chain(percs.iter().copied())
                .map(|k| self.inputs[&self.arms[k].input_key])
                .collect();
            reads.sort_unstable();
            reads.dedup();
            (reads, percs)
        };
        let total: usize = groups
            .iter()
            .map(|(_, js)| {
                let (r, p) = needs(js);
                r.len() + p.len() + js.len()
            })
            .sum();
        let bar = crate::progress::progress_bar(
            total,
            "ablate",
            "(reads, perceptions, replays)",
            progress,
        );
        let done: Vec<Vec<(usize, Scoring)>> = groups
            .par_iter()
            .map(|(t, js)| -> Result<Vec<(usize, Scoring)>, EvalError> {
                let t = *t;
                let (reads, percs) = needs(js);
                let mut recordings: BTreeMap<&str, Arc<Recording>> = BTreeMap::new();
                for k in reads {
                    let a = &self.arms[k];
                    let r = read_recording(&self.files[t], &a.input)
                        .map_err(|e| EvalError::Usage(e.to_string()))?;
                    recordings.insert(a.input_key.as_str(), Arc::new(r));
                    bar.inc(1);
                }
                let recording_of = |k: usize| &recordings[self.arms[k].input_key.as_str()];
                let mut recorded: BTreeMap<&str, Vec<Detections>> = BTreeMap::new();
                for k in percs {
                    let plan = fresh(&self.arms[k])?;
                    let d = record_detections(recording_of(k), plan, &self.files[t])?;
                    let key = self.arms[k].perception_key.as_deref().unwrap_or_default();
                    recorded.insert(key, d);
                    bar.inc(1);
                }
                js.par_iter()
                    .map(|&j| -> Result<(usize, Scoring), EvalError> {
                        let k = self.jobs[j].0;
                        let mut plan = fresh(&self.arms[k])?;
                        let det = self.arms[k]
                            .perception_key
                            .as_deref()
                            .and_then(|p| recorded.get(p));
                        if let (Some(i), Some(d)) = (plan.detections, det) {
                            plan.replace_with_recorded(i, d.clone())
                                .map_err(EvalError::Run)?;
                        }
                        let r = replay_plan(recording_of(k), plan, &self.files[t])?;
                        let scene = r
                            .recording
                            .scene()
                            .cloned()
                            .unwrap_or(serde_json::Value::Null);
                        // GUIDER only, under the configured label switch.
                        let scored: Vec<_> = score(&r, &self.cfg)
                            .into_iter()
                            .filter(|s| s.method == "guider" && s.labels == self.cfg.label_switch)
                            .collect();
                        bar.inc(1);
                        let mut rows = trial_rows(&self.files[t], &scene, &scored, &self.cfg);
                        for row in &mut rows {
                            row.method = self.arms[k].name.clone();
                        }
                        let skipped = crate::evaluate::unscored(&self.files[t], &scored)
                            .into_iter()
                            .map(|u| format!("{}: {u}", self.arms[k].name))
                            .collect();
                        Ok((j, (rows, skipped)))
                    })
                    .collect()
            })
            .collect::<Result<_, _>>()?;
        bar.finish_and_clear();
        let mut by_job: BTreeMap<usize, Scoring> = done.into_iter().flatten().collect();
        Ok(which
            .iter()
            .map(|j| by_job.remove(j).expect("every job ran"))
            .collect())
    }

    /// Writes the outputs from every job's rows (`rows[j]` of `jobs[j]`); returns the table.
    fn write(&self, out: &Path, seed: u64, rows: Vec<Scoring>) -> Result<String, EvalError> {
        let (arms, files, cfg) = (&self.arms, &self.files, &self.cfg);
        let jobs = &self.jobs;
        let mut per_arm: Vec<Vec<TrialRow>> = vec![Vec::new(); arms.len()];
        let base_rows: Vec<&[TrialRow]> = jobs
            .iter()
            .zip(&rows)
            .filter(|((k, _), _)| *k == 0)
            .map(|(_, (r, _))| r.as_slice())
            .collect();
        crate::evaluate::distinct_trials(files, &base_rows)?;
        let mut skipped = Vec::new();
        for (&(k, _), (r, u)) in jobs.iter().zip(rows) {
            per_arm[k].extend(r);
            skipped.extend(u);
        }
        for rows in &mut per_arm {
            rows.sort_by(crate::evaluate::trial_order);
        }

        // Per-trial rows of every arm.
        let mut csv = format!("variant,{}\n", crate::evaluate::TRIALS_HEADER);
        for rows in &per_arm {
            for r in rows {
                // The method column repeats GUIDER's name; the variant is the arm.
                let mut g = r.clone();
                g.method = "guider".into();
                csv += &format!(
                    "{},{}\n",
                    csv_name(&r.method),
                    crate::evaluate::trial_fields(&g)
                );
            }
        }
        let f = out.join("trials.csv");
        guider_bag::atomic::write(&f, csv).map_err(out_err(&f))?;

        // Each variant against the base.
        let boot = BootstrapConfig::default();
        let mut table = Vec::new();
        for (k, a) in arms.iter().enumerate().skip(1) {
            let mut rows: Vec<TrialRow> = per_arm[k]
                .iter()
                .cloned()
                .map(|mut r| {
                    r.method = "guider".into();
                    r
                })
                .collect();
            rows.extend(per_arm[0].iter().cloned().map(|mut r| {
                r.method = BASE.into();
                r
            }));
            for s in summarise_against(&rows, "guider", cfg) {
                let of = |m: &str| -> Vec<&TrialRow> {
                    rows.iter()
                        .filter(|r| {
                            r.phase == s.phase
                                && r.method == m
                                && (s.task == "pooled" || r.task == s.task)
                        })
                        .collect()
                };
                let (xa, xb) = paired_values(&of("guider"), &of(BASE), s.metric, s.reading);
                // The configured reading keeps the seed it had before readings were added.
                let key = if s.is_configured(cfg) {
                    format!("{}|{}|{}|{}", a.name, s.task, s.phase, s.metric)
                } else {
                    format!(
                        "{}|{}|{}|{}|{}",
                        a.name, s.task, s.phase, s.metric, s.reading
                    )
                };
                let seed = seed ^ guider_core::hash::fnv1a64(key.as_bytes());
                let ci = bootstrap_median_difference(&xa, &xb, &boot, seed).ok();
                table.push(AblationRow {
                    variant: a.name.clone(),
                    summary: s,
                    ci,
                });
            }
        }
        let mut csv = format!("variant,{},ci_lo,ci_hi\n", crate::evaluate::SUMMARY_HEADER);
        let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
        for r in &table {
            csv += &format!(
                "{},{},{},{}\n",
                csv_name(&r.variant),
                crate::evaluate::summary_fields(&r.summary),
                opt(r.ci.map(|c| c.lower)),
                opt(r.ci.map(|c| c.upper)),
            );
        }
        let f = out.join("ablation.csv");
        guider_bag::atomic::write(&f, csv).map_err(out_err(&f))?;
        let names: Vec<String> = arms.iter().skip(1).map(|a| a.name.clone()).collect();
        let mut md = ablation_md(&table, &names, &per_arm, files.len());
        md += &format!(
            "Work shared: each trial read {} time(s); perception run once per trial for each of {} distinct perception(s) over {} configs.\n",
            self.inputs.len(),
            self.perceptions.len(),
            arms.len()
        );
        md += &crate::evaluate::report_unscored(&skipped);
        let f = out.join("ablation.md");
        guider_bag::atomic::write(&f, &md).map_err(out_err(&f))?;
        #[cfg(feature = "plot")]
        {
            let bars = plot_bars(&table, &names);
            let f = out.join("ablation.png");
            crate::plot::ablation_png(&f, &names, &bars)
                .map_err(|e| EvalError::Run(e.to_string()))?;
        }
        Ok(md)
    }
}

/// A variant name as one CSV field (sweeps of lists hold commas).
fn csv_name(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The pooled row of a variant, phase and metric.
fn pooled<'a>(
    table: &'a [AblationRow],
    variant: &str,
    phase: &str,
    metric: &str,
) -> Option<&'a AblationRow> {
    table.iter().find(|r| {
        r.variant == variant
            && r.summary.task == "pooled"
            && r.summary.phase == phase
            && r.summary.metric == metric
    })
}

/// The four panels of the plot: (phase, metric, title).
#[cfg(feature = "plot")]
const PANELS: [(&str, &str, &str); 4] = [
    ("navigation", "stability_pct", "Navigation stability (pp)"),
    ("navigation", "rtcp_s", "Navigation RTCP (s)"),
    (
        "manipulation",
        "stability_pct",
        "Manipulation stability (pp)",
    ),
    ("manipulation", "rtcp_s", "Manipulation RTCP (s)"),
];

#[cfg(feature = "plot")]
fn plot_bars(table: &[AblationRow], names: &[String]) -> Vec<crate::plot::Panel> {
    PANELS
        .iter()
        .map(|&(phase, metric, title)| crate::plot::Panel {
            title: title.into(),
            rows: names
                .iter()
                .map(|n| {
                    pooled(table, n, phase, metric).map(|r| {
                        let c = r.ci.unwrap_or(crate::stats::BootstrapInterval {
                            estimate: f64::NAN,
                            lower: f64::NAN,
                            upper: f64::NAN,
                        });
                        [c.estimate, c.lower, c.upper]
                    })
                })
                .collect(),
        })
        .collect()
}

fn ablation_md(
    table: &[AblationRow],
    names: &[String],
    per_arm: &[Vec<TrialRow>],
    trials: usize,
) -> String {
    let mut s = format!(
        "# Ablation against the base config\n\n{trials} trials. Pooled over tasks: the variant's median ± MAD, then Δ = the median paired difference (variant − base) with its 95 % bootstrap interval, and the exact paired Wilcoxon p₂ (two-tailed). RTCP in s (higher is earlier), stability in %. Per-task rows are in `ablation.csv`. With n pairs the smallest possible p₂ is 2/2ⁿ (n = 5: 0.0625): simulate 20 or more participants before reading significance into a row.\n\n"
    );
    let base_of = |phase: &str, metric: &str| {
        names
            .iter()
            .find_map(|n| pooled(table, n, phase, metric))
            .map(|r| format!("{:.1} ± {:.1}", r.summary.b.median, r.summary.b.mad))
            .unwrap_or_else(|| "–".into())
    };
    for (phase, title) in [
        ("navigation", "Navigation"),
        ("manipulation", "Manipulation"),
    ] {
        s += &format!(
            "## {title}\n\nBase: RTCP {}, stability {}, correct at the end {}.\n\n| variant | n | RTCP | Δ RTCP [95 % CI] | p₂ | stability | Δ stability [95 % CI] | p₂ | correct at end |\n|---|---|---|---|---|---|---|---|---|\n",
            base_of(phase, "rtcp_s"),
            base_of(phase, "stability_pct"),
            correct(&per_arm[0], phase)
        );
        for (k, n) in names.iter().enumerate() {
            let cell = |metric: &str| -> (String, String, String, usize) {
                match pooled(table, n, phase, metric) {
                    None => ("–".into(), "–".into(), "–".into(), 0),
                    Some(r) => (
                        format!("{:.1} ± {:.1}", r.summary.a.median, r.summary.a.mad),
                        r.ci.map(|c| {
                            format!("{:+.1} [{:+.1}, {:+.1}]", c.estimate, c.lower, c.upper)
                        })
                        .unwrap_or_else(|| "–".into()),
                        r.summary
                            .p2
                            .map(|p| format!("{p:.3}"))
                            .unwrap_or_else(|| "–".into()),
                        r.summary.n,
                    ),
                }
            };
            let (rt, st) = (cell("rtcp_s"), cell("stability_pct"));
            s += &format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
                n.replace('|', "\\|"),
                rt.3.max(st.3),
                rt.0,
                rt.1,
                rt.2,
                st.0,
                st.1,
                st.2,
                correct(&per_arm[k + 1], phase)
            );
        }
        s += "\n";
    }
    s
}

fn correct(rows: &[TrialRow], phase: &str) -> String {
    let all: Vec<&TrialRow> = rows.iter().filter(|r| r.phase == phase).collect();
    format!(
        "{}/{}",
        all.iter().filter(|r| r.correct_at_end).count(),
        all.len()
    )
}
