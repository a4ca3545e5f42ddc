//! `guider evaluate TRIALS_DIR [--config C] --out DIR` (issue 5, item 6) and `guider study`
//! (item 7): every trial through GUIDER and the compared baselines, the paper's metrics per
//! phase, and the paper's statistics per task and pooled.
//!
//! Trials run in parallel (rayon); each trial's result depends on that trial only and results
//! are collected in file order, so every output is identical for any thread count.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::commands::{out_err, CliError};
use crate::replay::{replay, score, write_outputs, Scored};

/// One row of `trials.csv`.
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
    /// RTCP (s).
    pub rtcp_s: f64,
    /// Prediction stability (%).
    pub stability_pct: f64,
    /// Correct at contact / at the grasp command.
    pub correct_at_end: bool,
}

/// `P12` → 12, for ordering participants numerically.
pub fn participant_number(p: &str) -> u64 {
    p.trim_start_matches('P').parse().unwrap_or(u64::MAX)
}

/// The order of `trials.csv`: participants by number, then task, phase and method.
pub fn trial_order(a: &TrialRow, b: &TrialRow) -> std::cmp::Ordering {
    participant_number(&a.participant)
        .cmp(&participant_number(&b.participant))
        .then(a.participant.cmp(&b.participant))
        .then(a.task.cmp(&b.task))
        .then(a.phase.cmp(b.phase))
        .then(a.method.cmp(&b.method))
}

/// The trials of a folder: every `*.mcap` file, by name.
pub fn trial_files(dir: &Path) -> Result<Vec<PathBuf>, CliError> {
    let rd = std::fs::read_dir(dir).map_err(|e| {
        CliError::Usage(format!(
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
        return Err(CliError::Usage(format!(
            "{}: no .mcap trial in this folder (expected P<k>_T<n>.mcap, e.g. from `guider simulate`)",
            dir.display()
        )));
    }
    Ok(files)
}

/// The rows of one scored trial (participant and task from the labels, else from the file name
/// `P<k>_T<n>.mcap`).
pub fn trial_rows(path: &Path, rec_scene: &serde_json::Value, scored: &[Scored]) -> Vec<TrialRow> {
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
            s.metrics.as_ref().ok().map(|m| TrialRow {
                participant: participant.clone(),
                task: task.clone(),
                phase: s.phase.name(),
                method: s.method.clone(),
                rtcp_s: m.rtcp_s,
                stability_pct: m.stability_pct,
                correct_at_end: m.correct_at_end,
            })
        })
        .collect()
}

/// Evaluates every trial of `trials` with `config`; writes `out/trials.csv`, `out/summary.csv`,
/// `out/table.md` and, per trial, `out/trials/<name>/` (replay's outputs). Returns the table.
pub fn evaluate(
    trials: &Path,
    config: Option<&Path>,
    out: &Path,
    progress: bool,
) -> Result<String, CliError> {
    let files = trial_files(trials)?;
    // Fail on a bad config before any work.
    crate::commands::load_plan(config)?;
    std::fs::create_dir_all(out.join("trials")).map_err(out_err(out))?;
    let bar = crate::commands::progress_bar(files.len(), "evaluate", "trials", progress);
    let cfg = crate::metrics::MetricsConfig::default();
    let results: Vec<Result<Vec<TrialRow>, CliError>> = files
        .par_iter()
        .map(|f| {
            let r = replay(f, config)?;
            let stem = f
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            write_outputs(&r, &out.join("trials").join(&stem))?;
            let scored = score(&r, &cfg);
            let scene = r
                .recording
                .scene()
                .cloned()
                .unwrap_or(serde_json::Value::Null);
            bar.inc(1);
            Ok(trial_rows(f, &scene, &scored))
        })
        .collect();
    bar.finish_and_clear();
    let mut rows = Vec::new();
    for r in results {
        rows.extend(r?);
    }
    rows.sort_by(trial_order);
    let mut csv =
        String::from("participant,task,phase,method,rtcp_s,stability_pct,correct_at_end\n");
    for r in &rows {
        csv += &format!(
            "{},{},{},{},{},{},{}\n",
            r.participant, r.task, r.phase, r.method, r.rtcp_s, r.stability_pct, r.correct_at_end
        );
    }
    let f = out.join("trials.csv");
    std::fs::write(&f, csv).map_err(out_err(&f))?;
    let summary = summarise(&rows);
    let mut csv = format!("{SUMMARY_HEADER}\n");
    for s in &summary {
        csv += &format!("{}\n", summary_fields(s));
    }
    let f = out.join("summary.csv");
    std::fs::write(&f, csv).map_err(out_err(&f))?;
    let table = table_md(&summary, &rows);
    let f = out.join("table.md");
    std::fs::write(&f, &table).map_err(out_err(&f))?;
    Ok(table)
}

/// The header of `summary.csv`.
pub const SUMMARY_HEADER: &str =
    "task,phase,metric,method_a,method_b,median_a,mad_a,median_b,mad_b,n,p2,p1,r_bs";

/// A row of `summary.csv` as its comma-separated fields (no newline); an absent statistic is
/// an empty field.
pub fn summary_fields(s: &SummaryRow) -> String {
    let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    format!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{}",
        s.task,
        s.phase,
        s.metric,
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

/// Per task and pooled, per phase, per metric: GUIDER against each other method of that phase,
/// paired by (participant, task).
pub fn summarise(rows: &[TrialRow]) -> Vec<SummaryRow> {
    summarise_against(rows, "guider")
}

/// The metric's values of the pairs (same participant and task) of two row sets, in `a` order.
pub fn paired_values(a: &[&TrialRow], b: &[&TrialRow], metric: &str) -> (Vec<f64>, Vec<f64>) {
    let val = |r: &TrialRow| {
        if metric == "rtcp_s" {
            r.rtcp_s
        } else {
            r.stability_pct
        }
    };
    let mut xa = Vec::new();
    let mut xb = Vec::new();
    for ra in a {
        if let Some(rb) = b
            .iter()
            .find(|rb| rb.participant == ra.participant && rb.task == ra.task)
        {
            xa.push(val(ra));
            xb.push(val(rb));
        }
    }
    (xa, xb)
}

/// Like [`summarise`] with `method_a` in GUIDER's place: every other method of a phase is
/// compared with it.
pub fn summarise_against(rows: &[TrialRow], method_a: &str) -> Vec<SummaryRow> {
    let mut tasks: Vec<String> = rows.iter().map(|r| r.task.clone()).collect();
    tasks.sort();
    tasks.dedup();
    tasks.push("pooled".into());
    let mut out = Vec::new();
    for task in &tasks {
        for phase in ["navigation", "manipulation"] {
            let of = |m: &str| -> Vec<&TrialRow> {
                rows.iter()
                    .filter(|r| {
                        r.phase == phase && r.method == m && (task == "pooled" || &r.task == task)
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
                    let (a, b) = paired_values(&a_rows, &b_rows, metric);
                    if a.is_empty() {
                        continue;
                    }
                    let (ma, mb) =
                        match (crate::stats::median_mad(&a), crate::stats::median_mad(&b)) {
                            (Ok(x), Ok(y)) => (x, y),
                            _ => continue,
                        };
                    let test = crate::stats::wilcoxon_signed_rank(&a, &b).ok().flatten();
                    out.push(SummaryRow {
                        task: task.clone(),
                        phase,
                        metric,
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
    out
}

fn table_md(summary: &[SummaryRow], rows: &[TrialRow]) -> String {
    let mut s = String::from(
        "# Paired intent prediction results\n\nMedian ± MAD over participants; exact paired Wilcoxon signed-rank test (p₂ two-tailed, p₁ one-tailed with GUIDER greater, honest), matched-pairs rank-biserial r (positive: GUIDER greater); \"–\" where every difference is zero. RTCP in s (higher is earlier), stability in %.\n\n",
    );
    for phase in ["navigation", "manipulation"] {
        let rs: Vec<&SummaryRow> = summary.iter().filter(|r| r.phase == phase).collect();
        if rs.is_empty() {
            continue;
        }
        s += &format!(
            "## {}\n\n| task | baseline | n | RTCP GUIDER | RTCP baseline | p₂ / p₁ / r | stability GUIDER | stability baseline | p₂ / p₁ / r |\n|---|---|---|---|---|---|---|---|---|\n",
            if phase == "navigation" { "Navigation" } else { "Manipulation" }
        );
        let mut keys: Vec<(String, String)> = rs
            .iter()
            .map(|r| (r.task.clone(), r.method_b.clone()))
            .collect();
        keys.dedup();
        for (task, b) in keys {
            let get = |metric: &str| {
                rs.iter()
                    .find(|r| r.task == task && r.method_b == b && r.metric == metric)
            };
            let cell = |r: Option<&&SummaryRow>| {
                r.map(|r| {
                    (
                        format!("{:.1} ± {:.1}", r.a.median, r.a.mad),
                        format!("{:.1} ± {:.1}", r.b.median, r.b.mad),
                        match (r.p2, r.p1, r.r_bs) {
                            (Some(p2), Some(p1), Some(rb)) => {
                                format!("{p2:.3} / {p1:.3} / {rb:+.2}")
                            }
                            _ => "–".into(),
                        },
                        r.n,
                    )
                })
            };
            let (Some(rt), Some(st)) = (cell(get("rtcp_s")), cell(get("stability_pct"))) else {
                continue;
            };
            s += &format!(
                "| {task} | {b} | {} | {} | {} | {} | {} | {} | {} |\n",
                rt.3, rt.0, rt.1, rt.2, st.0, st.1, st.2
            );
        }
        // Correct at the end, per method.
        let mut methods: Vec<&str> = rows
            .iter()
            .filter(|r| r.phase == phase)
            .map(|r| r.method.as_str())
            .collect();
        methods.sort();
        methods.dedup();
        s += "\nCorrect at the end of the phase: ";
        let parts: Vec<String> = methods
            .iter()
            .map(|m| {
                let all: Vec<&TrialRow> = rows
                    .iter()
                    .filter(|r| r.phase == phase && r.method == *m)
                    .collect();
                let ok = all.iter().filter(|r| r.correct_at_end).count();
                format!("{m} {ok}/{}", all.len())
            })
            .collect();
        s += &parts.join(", ");
        s += "\n\n";
    }
    s
}

/// `guider study --out DIR`: simulate the 25 trials into `DIR/trials` (once: kept when they are
/// already there from the same seed) and evaluate them into `DIR/evaluation`; returns the table.
pub fn study(out: &Path, seed: u64, progress: bool) -> Result<String, CliError> {
    let trials = out.join("trials");
    let stamp = trials.join("study.json");
    let want = serde_json::json!({"participants": 5, "tasks": ["T1", "T2", "T3", "T4", "T5"], "seed": seed, "guider": env!("CARGO_PKG_VERSION")});
    let cached = std::fs::read_to_string(&stamp)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| v == want)
        && (1..=5).all(|k| (1..=5).all(|t| trials.join(format!("P{k}_T{t}.mcap")).is_file()));
    if !cached {
        crate::simulate::simulate(&crate::simulate::SimulateArgs {
            out: &trials,
            participants: 5,
            tasks: (1..=5).map(|t| format!("T{t}")).collect(),
            seed,
            world: None,
            progress,
        })?;
        std::fs::write(&stamp, want.to_string()).map_err(out_err(&stamp))?;
    }
    evaluate(&trials, None, &out.join("evaluation"), progress)
}
