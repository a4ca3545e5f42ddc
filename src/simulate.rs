//! `guider simulate` and `guider inspect`: the synthetic benchmark's trials as rosbag2 MCAP files,
//! and a summary of any recording.

use std::path::Path;

use rayon::prelude::*;

use crate::commands::{out_err, CliError};
use guider_eval::shard::{Shard, ShardManifest};

/// What `guider simulate` does: which participants, which tasks, which seed, which world.
#[derive(Debug, Clone)]
pub struct SimulateArgs<'a> {
    /// Output folder (`P<k>_T<n>.mcap` for every pair).
    pub out: &'a Path,
    /// Participants 1..=n (1-5 are the five styles; beyond, seeded draws from them).
    pub participants: u32,
    /// Task names (`T1` ... `T5`, or task files).
    pub tasks: Vec<String>,
    /// Study seed.
    pub seed: u64,
    /// A world file instead of the built-in warehouse.
    pub world: Option<&'a Path>,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Only this shard's trials, with a `shard.json` for `guider merge` (issue 18).
    pub shard: Option<Shard>,
}

fn sim_err(e: guider_sim::SimError) -> CliError {
    CliError::Usage(e.to_string())
}

/// A task by built-in name (`T1`) or as a TOML file.
fn load_task(name: &str) -> Result<guider_sim::Task, CliError> {
    if guider_sim::defaults::task_toml(name).is_some() {
        return guider_sim::defaults::task(name).map_err(sim_err);
    }
    let p = Path::new(name);
    if p.extension().is_some_and(|e| e == "toml") {
        let text = std::fs::read_to_string(p)
            .map_err(|e| CliError::Usage(format!("{}: cannot read task file: {e}", p.display())))?;
        return guider_sim::Task::from_toml_str(&text)
            .map_err(|e| CliError::Usage(format!("{}: {e}", p.display())));
    }
    Err(CliError::Usage(format!(
        "--tasks: {name:?} is neither a built-in task (T1 ... T5) nor a .toml task file"
    )))
}

/// The most participants one `simulate` (or `study`) runs: 10⁶ (5·10⁶ trials, weeks of work
/// and terabytes of recordings); a larger number is a typo.
pub const MAX_PARTICIPANTS: u32 = 1_000_000;

/// Runs the trials and writes one MCAP file per (participant, task); returns the text to print.
///
/// Trials run in parallel (rayon), each from its own seed (study seed, participant, task) and
/// into its own file, so the files are byte-identical for any thread count.
pub fn simulate(a: &SimulateArgs<'_>) -> Result<String, CliError> {
    if a.participants == 0 || a.participants > MAX_PARTICIPANTS {
        return Err(CliError::Usage(format!(
            "--participants: {}; expected 1 to {MAX_PARTICIPANTS}",
            a.participants
        )));
    }
    let world = match a.world {
        None => guider_sim::defaults::warehouse().map_err(sim_err)?,
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| {
                CliError::Usage(format!("{}: cannot read world file: {e}", p.display()))
            })?;
            guider_sim::World::from_toml_str(&text)
                .map_err(|e| CliError::Usage(format!("{}: {e}", p.display())))?
        }
    };
    let tasks: Vec<guider_sim::Task> = a
        .tasks
        .iter()
        .map(|t| load_task(t))
        .collect::<Result<_, _>>()?;
    for t in &tasks {
        t.check_world(&world).map_err(sim_err)?;
    }
    // Each (participant, task) is one file, `P<k>_<task>.mcap`: a task given twice would have
    // two threads write one file.
    let mut seen = std::collections::BTreeSet::new();
    for t in &tasks {
        if !seen.insert(t.name()) {
            return Err(CliError::Usage(format!(
                "--tasks: {} given twice; each task is simulated once per participant (P<k>_{}.mcap)",
                t.name(),
                t.name()
            )));
        }
    }
    let styles: Vec<guider_sim::Style> = (1..=a.participants)
        .map(|k| guider_sim::Style::participant(k, a.seed))
        .collect::<Result<_, _>>()
        .map_err(sim_err)?;
    std::fs::create_dir_all(a.out).map_err(out_err(a.out))?;
    // The world's grid as a map_server map, for `guider nav` and for people.
    crate::demo::write_map(a.out, "map", world.grid()).map_err(out_err(a.out))?;
    let all: Vec<(u32, usize)> = (1..=a.participants)
        .flat_map(|k| (0..tasks.len()).map(move |t| (k, t)))
        .collect();
    let unit = |&(k, t): &(u32, usize)| format!("P{k}_{}.mcap", tasks[t].name());
    let jobs: Vec<(u32, usize)> = match a.shard {
        None => all.clone(),
        Some(sh) => sh.select(all.len()).into_iter().map(|i| all[i]).collect(),
    };
    let bar = guider_eval::progress::progress_bar(jobs.len(), "simulate", "trials", a.progress);
    let results: Vec<Result<String, CliError>> = jobs
        .par_iter()
        .map(|&(k, t)| {
            let task = &tasks[t];
            let trial = guider_sim::simulate(&world, task, &styles[k as usize - 1], k, a.seed)
                .map_err(sim_err)?;
            let name = format!("P{k}_{}.mcap", task.name());
            let path = a.out.join(&name);
            crate::record::write_trial(&trial, &path)
                .map_err(|e| CliError::Output(path.clone(), e.to_string()))?;
            bar.inc(1);
            Ok(name)
        })
        .collect();
    bar.finish_and_clear();
    let mut names = Vec::new();
    for r in results {
        names.push(r?);
    }
    if let Some(sh) = a.shard {
        let mut inputs = std::collections::BTreeMap::new();
        for p in a.world.iter().copied().chain(
            a.tasks
                .iter()
                .map(Path::new)
                .filter(|p| p.extension().is_some_and(|e| e == "toml")),
        ) {
            inputs.insert(p.display().to_string(), guider_eval::shard::file_hash(p)?);
        }
        let m = ShardManifest::new(
            "simulate",
            sh,
            simulate_key(a.participants, &a.tasks, a.seed, a.world),
            Default::default(),
            inputs,
            all.iter().map(unit).collect(),
        );
        guider_eval::shard::write_manifest(a.out, &m)?;
        return Ok(format!(
            "shard {sh}: {} of {} trials in {}; merge the {} parts with `guider merge`\n",
            names.len(),
            all.len(),
            a.out.display(),
            sh.n
        ));
    }
    Ok(format!(
        "{} trials ({} participants × {} tasks, seed {}) in {}\n",
        names.len(),
        a.participants,
        tasks.len(),
        a.seed,
        a.out.display()
    ))
}

/// `guider inspect FILE.mcap [--config C]`: every topic (type, count, rate, span), which of the
/// config's inputs each feeds and which are missing, then, when replay can read it as a trial,
/// the trial's scene, ground truth and events.
pub fn inspect(path: &Path, config: Option<&Path>) -> Result<String, CliError> {
    let summary = guider_bag::summary(path).map_err(|e| CliError::Usage(e.to_string()))?;
    let mut text = format!("{summary}");
    if !text.ends_with('\n') {
        text.push('\n');
    }
    let plan = crate::commands::load_plan(config)?;
    let settings =
        guider_bag::recording::InputSettings::from_plan(&plan).map_err(CliError::Config)?;
    let inputs = guider_bag::input_topics::input_topics(&summary.topics, &settings);
    text += &format!(
        "guider's inputs ([input.topics] of {}):\n",
        plan.source.display()
    );
    text += &guider_bag::input_topics::describe(&summary.topics, &inputs);
    if inputs.iter().any(|i| i.is_problem()) {
        text += "replay needs the inputs marked MISSING or WRONG TYPE: name their topics under \
                 [input.topics] of a config (docs/config.md) and pass it with --config\n";
        return Ok(text);
    }
    let rec = match guider_bag::recording::read_recording(path, &settings) {
        Ok(rec) => rec,
        Err(e) => {
            text += &format!("replay would stop: {e}\n");
            eprintln!("warning: replay would stop: {e}");
            return Ok(text);
        }
    };
    let secs = |t: i64| (t - rec.start_ns) as f64 * 1e-9;
    if let Some(scene) = rec.scene() {
        text += &format!(
            "trial: participant {} ({}), task {}, seed {}, world {}\n",
            scene["participant"], scene["style"], scene["task"], scene["seed"], scene["world"]
        );
        if let Some(objs) = scene["objects"].as_array() {
            text += "objects on the goal table:\n";
            for o in objs {
                text += &format!(
                    "  {:<16} region {:<4} feasible {:<5} centroid {}\n",
                    o["name"].as_str().unwrap_or("?"),
                    o["region"].as_str().unwrap_or("?"),
                    o["feasible"],
                    o["centroid"]
                );
            }
        }
    }
    let intents: Vec<String> = rec
        .labels
        .iter()
        .filter(|(_, v)| v.get("kind").and_then(|k| k.as_str()) == Some("intent"))
        .map(|(t, v)| {
            format!(
                "  {:>8.3} s  region {} object {}\n",
                secs(*t),
                v["region"].as_str().unwrap_or("-"),
                v["object"].as_str().unwrap_or("-")
            )
        })
        .collect();
    if !intents.is_empty() {
        text += "intended goal (ground truth):\n";
        text += &intents.concat();
    }
    if !rec.events.is_empty() {
        text += "events:\n";
        for (t, v) in &rec.events {
            let detail = v.get("detail").map(|d| format!(" {d}")).unwrap_or_default();
            text += &format!(
                "  {:>8.3} s  {}{detail}\n",
                secs(*t),
                v["event"].as_str().unwrap_or("?")
            );
        }
    }
    for w in &rec.warnings {
        text += &format!("warning: {w}\n");
    }
    Ok(text)
}

/// What made a `guider simulate` folder (its `guider-run.json` key): the participants, the
/// tasks, the seed, the world (the file's FNV-1a hash, or `built-in`) and the simulator's output
/// format (`trials`: issue 14's Cartesian arm and `reaction` events are format 2), so that
/// trials from an older simulator or other settings are never taken for these.
pub fn simulate_key(
    participants: u32,
    tasks: &[String],
    seed: u64,
    world: Option<&Path>,
) -> std::collections::BTreeMap<String, String> {
    let world = match world {
        None => "built-in".to_string(),
        Some(p) => match std::fs::read(p) {
            Ok(b) => format!(
                "{} fnv1a64:{:016x}",
                p.display(),
                guider_core::hash::fnv1a64(&b)
            ),
            Err(_) => p.display().to_string(),
        },
    };
    [
        ("participants", participants.to_string()),
        ("tasks", tasks.join(",")),
        ("seed", seed.to_string()),
        ("world", world),
        ("trials", "2".to_string()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect()
}

/// `guider study --out DIR`: simulate the 25 trials into `DIR/trials` (once: kept when that
/// folder is a finished `guider simulate` run of this guider version with the same key, see
/// [`simulate_key`]) and evaluate them into `DIR/evaluation`; returns the table. `force` clears
/// either folder when it holds files no guider run wrote.
pub fn study(
    out: &Path,
    seed: u64,
    participants: u32,
    progress: bool,
    force: bool,
) -> Result<String, CliError> {
    use guider_bag::output_dir::{read_manifest, OutputDir};
    let trials = out.join("trials");
    let tasks: Vec<String> = (1..=5).map(|t| format!("T{t}")).collect();
    let want = simulate_key(participants, &tasks, seed, None);
    let cached = read_manifest(&trials).ok().flatten().is_some_and(|m| {
        m.complete
            && m.command == "simulate"
            && m.guider == env!("CARGO_PKG_VERSION")
            && m.key == want
    });
    if !cached {
        let dir = OutputDir::prepare(&trials, "simulate", want, &[], force)?;
        let done = simulate(&SimulateArgs {
            out: &trials,
            participants,
            tasks,
            seed,
            world: None,
            progress,
            shard: None,
        });
        dir.close(done)?;
    }
    let evaluation = out.join("evaluation");
    let key = [("trials".to_string(), trials.display().to_string())].into();
    let dir = OutputDir::prepare(&evaluation, "evaluate", key, &[&trials], force)?;
    let table = crate::commands::config_source().and_then(|s| {
        Ok(guider_eval::evaluate::evaluate(
            &s,
            &trials,
            None,
            &evaluation,
            progress,
        )?)
    });
    dir.close(table)
}

/// `guider merge PART_DIR... --out DIR`: the parts of one sharded `simulate`, `evaluate` or
/// `ablate` (checked by [`guider_eval::shard::read_parts`]) put together into the files the
/// command writes in one process, byte for byte.
pub fn merge(parts: &[std::path::PathBuf], out: &Path) -> Result<String, CliError> {
    let parts = guider_eval::shard::read_parts(parts)?;
    let command = parts[0].1.command.clone();
    let text = match command.as_str() {
        "simulate" => merge_simulation(&parts, out)?,
        "evaluate" => crate::commands::with_source(|s| {
            guider_eval::evaluate::merge_evaluation(s, &parts, out)
        })?,
        "ablate" => {
            crate::commands::with_source(|s| guider_eval::ablate::merge_ablation(s, &parts, out))?
        }
        c => {
            return Err(CliError::Usage(format!(
                "{}: parts of `guider {c}` cannot be merged (simulate, evaluate, ablate)",
                parts[0].0.display()
            )))
        }
    };
    Ok(format!(
        "merged {} parts of `guider {command}` into {}\n{text}",
        parts.len(),
        out.display()
    ))
}

/// The trials of every part, and the world's map from the first (every shard writes the same).
fn merge_simulation(
    parts: &[(std::path::PathBuf, ShardManifest)],
    out: &Path,
) -> Result<String, CliError> {
    std::fs::create_dir_all(out).map_err(out_err(out))?;
    for (p, m) in parts {
        for u in &m.mine {
            let from = p.join(u);
            if !from.is_file() {
                return Err(CliError::Usage(format!(
                    "{}: trial {u} of shard {}/{} is missing",
                    p.display(),
                    m.shard,
                    m.shards
                )));
            }
            guider_eval::shard::link_or_copy(&from, &out.join(u))?;
        }
    }
    let first = &parts[0].0;
    for f in ["map.yaml", "map.png", "map.pgm"] {
        if first.join(f).is_file() {
            guider_eval::shard::link_or_copy(&first.join(f), &out.join(f))?;
        }
    }
    Ok(format!("{} trials\n", parts[0].1.units.len()))
}
