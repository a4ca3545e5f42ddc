//! The `guider` command line, as a library function: the `guider` binary is `guider::cli::main()`,
//! and a crate that brings its own plugins builds the same program with them linked:
//!
//! ```no_run
//! fn main() -> std::process::ExitCode {
//!     // my_plugins::link();   // keep the plugin crate's registrations (docs/plugins.md)
//!     guider::cli::main()
//! }
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::commands::{self, CliError};
use clap::{Parser, Subcommand};
use guider_bag::output_dir::{refuse_file_overwriting_input, OutputDir};
use guider_eval::shard::Shard;

/// `--shard K/N`.
fn parse_shard(s: &str) -> Result<Shard, String> {
    Shard::parse(s)
}

/// GUIDER: global user intent dual-phase estimation for teleoperated mobile manipulators.
#[derive(Parser)]
#[command(name = "guider", version, about)]
struct Cli {
    /// No progress bars (simulate, evaluate, ablate, perception-bench). Without it they are drawn
    /// on stderr, and only when stderr is a terminal.
    #[arg(long, short, global = true)]
    quiet: bool,
    /// Clear an output folder that holds files no guider run wrote. Without it such a folder is
    /// refused; a folder a guider run wrote is always emptied of that run's files first, so that
    /// two runs' outputs never mix (`guider-run.json` lists each run's files).
    #[arg(long, global = true)]
    force: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the built-in demo scene (navigation and end-effector phases) on the default config.
    Demo {
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Navigation phase: the Synergy Map over a map_server map from base odometry.
    Nav {
        /// ROS map_server map YAML.
        #[arg(long)]
        map: PathBuf,
        /// Odometry CSV with header t,x,y,vx,vy (s, m, m/s; map frame).
        #[arg(long)]
        odom: PathBuf,
        /// Pipeline config (default: the built-in configs/guider.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Manipulation phase: end-effector probability evolution over given objects.
    Eef {
        /// Objects JSON: [{"id", "centroid": [x,y,z], "p0"}, ...].
        #[arg(long)]
        objects: PathBuf,
        /// TCP CSV with header t,x,y,z (s, m; same frame as the objects).
        #[arg(long)]
        tcp: PathBuf,
        /// Pipeline config (default: the built-in configs/guider.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Scene acquisition: fuse view_<k>_depth.png, view_<k>_camera.yaml, view_<k>_pose.json into one PLY.
    Scan {
        /// Folder holding the views.
        #[arg(long)]
        views: PathBuf,
        /// Scan config: TOML with d_min, voxel, workspace, z_min, z_max (default: configs/scan.toml's paper values).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output PLY.
        #[arg(long)]
        out: PathBuf,
    },
    /// Manipulation perception: one RGB-D snapshot to ranked, feasibility-checked objects.
    Perceive {
        /// RGB image (8-bit PNG).
        #[arg(long)]
        rgb: PathBuf,
        /// Depth image (16-bit PNG, millimetres, 0 = no reading).
        #[arg(long)]
        depth: PathBuf,
        /// ROS camera-info YAML.
        #[arg(long)]
        camera: PathBuf,
        /// Camera optical frame in the base frame: {"translation": [x, y, z], "rotation": [qx, qy, qz, qw]}.
        #[arg(long)]
        pose: Option<PathBuf>,
        /// Pipeline config (default: the built-in configs/guider.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Print each perception stage's wall time to stderr.
        #[arg(long)]
        timings: bool,
        /// Write objects.json and plane.json only: no stages/*.npy, stages/*.png, prompts.png, clusters.ply.
        #[arg(long)]
        no_stages: bool,
    },
    /// Perception benchmark: render random tabletop scenes (or read a folder of them), run `perceive` on each, score it against the truth.
    #[command(name = "perception-bench")]
    PerceptionBench {
        /// Number of scenes to render into OUT/scenes (with --seed).
        #[arg(long, required_unless_present = "from", conflicts_with = "from")]
        scenes: Option<u32>,
        /// Benchmark seed (scene i uses a seed derived from it and i).
        #[arg(long, default_value_t = 0, conflicts_with = "from")]
        seed: u64,
        /// Score the scenes of this folder (DIR/scenes/<id>/...) instead of rendering.
        #[arg(long)]
        from: Option<PathBuf>,
        /// Pipeline config (default: the built-in configs/guider.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output folder: scenes/, scenes.csv, objects.csv, timings.csv, summary.md, summary.png.
        #[arg(long)]
        out: PathBuf,
        /// Also write each scene's stage images (out/stages/*.png, prompts.png, clusters.ply; timed with them).
        #[arg(long)]
        stage_images: bool,
    },
    /// Simulate the synthetic benchmark: every participant doing every task, one rosbag2 MCAP file each.
    Simulate {
        /// Output folder: P<k>_T<n>.mcap for every pair, and the world's map (map.yaml, map.png).
        #[arg(long)]
        out: PathBuf,
        /// Participants 1..=N (1-5 are the five styles; further ones are seeded draws from them).
        #[arg(long, default_value_t = 5, allow_negative_numbers = true)]
        participants: u32,
        /// Tasks, comma-separated: built-in names (T1 ... T5) or task TOML files.
        #[arg(long, value_delimiter = ',', default_value = "T1,T2,T3,T4,T5")]
        tasks: Vec<String>,
        /// Study seed: the same seed gives byte-identical files.
        #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
        seed: u64,
        /// A world TOML file instead of the built-in warehouse (configs/worlds/warehouse.toml).
        #[arg(long)]
        world: Option<PathBuf>,
        /// Do only shard K of N of the work (1 ≤ K ≤ N): every N-th unit from the K-th, written
        /// with a shard.json for `guider merge` (docs/cluster.md).
        #[arg(long, value_name = "K/N", value_parser = parse_shard)]
        shard: Option<Shard>,
    },
    /// Replay one recording (simulated or real) through the dual-phase pipeline: timeline, metrics, plots.
    Replay {
        /// The recording: one .mcap file or a rosbag2 folder.
        trial: PathBuf,
        /// Pipeline config (default: the built-in configs/guider.toml); its [input] table names the topics.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output folder: timeline.csv, metrics.json, belief_{start,handover,end}.png, probabilities.png.
        #[arg(long)]
        out: PathBuf,
        /// Also write DIR/intent.mcap: the Synergy Map, its peak, the object probabilities and the
        /// predictions as ROS 2 messages at the recording's times, to open beside it in Foxglove
        /// (docs/foxglove.md).
        #[arg(long)]
        mcap: bool,
        /// Most cells of one Synergy Map message in intent.mcap; a larger map is down-sampled
        /// (each cell the maximum of its block). 0: full resolution.
        #[arg(long, value_name = "N", requires = "mcap", default_value_t = guider_eval::intent_mcap::DEFAULT_MAX_CELLS)]
        mcap_max_cells: usize,
    },
    /// Evaluate every trial of a folder: GUIDER and the baselines, metrics per phase, the paper's statistics.
    Evaluate {
        /// Folder of trials (*.mcap, e.g. from `guider simulate`).
        trials: PathBuf,
        /// Pipeline config (default: the built-in configs/guider.toml).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output folder: trials.csv, summary.csv, table.md, trials/<name>/.
        #[arg(long)]
        out: PathBuf,
        /// Do only shard K of N of the work (1 ≤ K ≤ N): every N-th unit from the K-th, written
        /// with a shard.json for `guider merge` (docs/cluster.md).
        #[arg(long, value_name = "K/N", value_parser = parse_shard)]
        shard: Option<Shard>,
    },
    /// Every variant of a base config over the same trials, each paired with the base: an
    /// ablation or sensitivity study from config files alone.
    Ablate {
        /// The base pipeline config.
        #[arg(long)]
        base: PathBuf,
        /// Variant files (each `extends` the base and changes a few keys; `{ sweep = [...] }`
        /// makes one variant per value).
        #[arg(required = true)]
        variants: Vec<PathBuf>,
        /// Folder of trials (*.mcap, e.g. from `guider simulate`).
        #[arg(long)]
        trials: PathBuf,
        /// Output folder: ablation.csv, ablation.md, ablation.png, trials.csv.
        #[arg(long)]
        out: PathBuf,
        /// Seed of the bootstrap intervals.
        #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
        seed: u64,
        /// Do only shard K of N of the work (1 ≤ K ≤ N): every N-th unit from the K-th, written
        /// with a shard.json for `guider merge` (docs/cluster.md).
        #[arg(long, value_name = "K/N", value_parser = parse_shard)]
        shard: Option<Shard>,
    },
    /// Put the parts of a sharded simulate, evaluate or ablate together: the files one process
    /// writes, byte for byte; a shard missing or given twice, or parts of another study, is an error.
    Merge {
        /// The parts: the --out folders of the shards (any order).
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
    },
    /// Write Slurm scripts for a sharded run: a job array (one shard per task), a merge job that
    /// waits for it, and submit.sh that submits both (docs/cluster.md). Its own options may
    /// also come after the command (`slurm-script ablate ... --shards 4 --scripts DIR`).
    SlurmScript {
        /// Number of shards (array tasks); required.
        #[arg(long)]
        shards: Option<u32>,
        /// Folder for the scripts (array.sbatch, merge.sbatch, submit.sh), the parts (parts/K)
        /// and the logs (logs/); required.
        #[arg(long)]
        scripts: Option<PathBuf>,
        /// Slurm partition (default: the cluster's default partition).
        #[arg(long)]
        partition: Option<String>,
        /// Time limit per array task, as Slurm takes it (default: from the measured cost per unit,
        /// docs/cluster.md).
        #[arg(long)]
        time: Option<String>,
        /// CPUs per array task (default 2).
        #[arg(long)]
        cpus: Option<u32>,
        /// Memory per array task, as Slurm takes it (default: from the measured peak, docs/cluster.md).
        #[arg(long)]
        mem: Option<String>,
        /// The command to shard: simulate, evaluate or ablate with its arguments, --out being
        /// where the merged result goes.
        #[arg(required = true, trailing_var_arg = true, allow_hyphen_values = true)]
        command: Vec<String>,
    },
    /// The whole study on built-in defaults: simulate the 25 trials (once, cached) and evaluate them.
    Study {
        /// Output folder: trials/ (the recordings) and evaluation/.
        #[arg(long)]
        out: PathBuf,
        /// Study seed.
        #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
        seed: u64,
        /// Simulated participants (each does T1–T5); the paper had 5.
        #[arg(long, default_value_t = 5, allow_negative_numbers = true)]
        participants: u32,
    },
    /// Summarise any recording (one .mcap file or a rosbag2 folder): every topic with its type, count,
    /// rate and time span; which of guider's inputs each feeds; a guider trial's labels and events.
    Inspect {
        /// The recording.
        file: PathBuf,
        /// Pipeline config whose [input.topics] names the topics (default: the built-in
        /// configs/guider.toml): which topic feeds which input, which inputs are missing.
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Validate a pipeline config.
    Check {
        /// The config file.
        config: PathBuf,
        /// Print the resolved pipeline and its execution order.
        #[arg(long)]
        print_plan: bool,
    },
    /// List every registered plugin with its parameters.
    Plugins,
    /// The built-in pipeline and the tool files it can name, embedded in this program: print one,
    /// list them, or write them all into a folder to start a variant from.
    Config {
        /// Print this built-in file (default: guider.toml, the built-in pipeline).
        #[arg(long, num_args = 0..=1, default_missing_value = "guider.toml", value_name = "NAME")]
        print: Option<String>,
        /// List the built-in files.
        #[arg(long, conflicts_with = "print")]
        list: bool,
        /// Write every built-in file into this folder (guider.toml, tools/*.toml); an existing
        /// file is not overwritten.
        #[arg(long, conflicts_with_all = ["print", "list"], value_name = "DIR")]
        write: Option<PathBuf>,
    },
    /// Train the learned manipulation baseline (`manip.learned_forecast`): a mixture density
    /// network over the last second of TCP motion, on the manipulation phases of a folder of trials.
    TrainForecaster {
        /// Folder of training trials (*.mcap, e.g. `guider simulate --seed 100 --participants 20`).
        #[arg(long)]
        trials: PathBuf,
        /// The model file to write (JSON: manifest and weights).
        #[arg(long)]
        out: PathBuf,
        /// Seed of the initial weights and of the mini-batch order.
        #[arg(long, default_value_t = 0, allow_negative_numbers = true)]
        seed: u64,
        /// Passes over the training samples (the epoch with the lowest validation NLL is kept).
        #[arg(long, default_value_t = 60)]
        epochs: usize,
        /// Units per hidden layer (two hidden layers).
        #[arg(long, default_value_t = 64)]
        hidden: usize,
        /// Gaussian mixture components (at least 3).
        #[arg(long, default_value_t = 3)]
        components: usize,
        /// Forecast horizons (s), comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "1.0")]
        horizons: Vec<f64>,
        /// Leave out the trials of participants numbered below this (1-5 are the five built-in
        /// styles, the same on every seed; 6 trains on seeded draws only).
        #[arg(long, default_value_t = 1)]
        first_participant: u32,
        /// A folder of further trials (another seed) to score the model on; recorded in the manifest.
        #[arg(long)]
        test: Option<PathBuf>,
    },
}

/// Parses the command line, runs the command, prints its text or a one-line error; exit code 2
/// on any error a user can cause.
pub fn main() -> ExitCode {
    crate::link_plugins();
    match Cli::try_parse() {
        Ok(cli) => ExitCode::from(hoisted_run(cli)),
        Err(e) => ExitCode::from(clap_error(&e)),
    }
}

/// [`run`] after [`hoist_slurm_options`]; its error is one line, exit code 2.
fn hoisted_run(cli: Cli) -> u8 {
    match hoist_slurm_options(cli) {
        Ok(cli) => run(cli),
        Err(m) => {
            eprintln!("error: {m} (see `guider slurm-script --help`)");
            2
        }
    }
}

/// `slurm-script`'s own options written after the command it shards (`slurm-script ablate
/// ... --shards 4`, as docs/cluster.md allows) are moved out of the command's words; none of
/// them is an option of simulate, evaluate or ablate. Then `--shards` and `--scripts` must be
/// there, each once.
fn hoist_slurm_options(mut cli: Cli) -> Result<Cli, String> {
    let Command::SlurmScript {
        shards,
        scripts,
        partition,
        time,
        cpus,
        mem,
        command,
    } = &mut cli.command
    else {
        return Ok(cli);
    };
    let mut kept = Vec::with_capacity(command.len());
    let mut words = std::mem::take(command).into_iter();
    if let Some(first) = words.next() {
        kept.push(first);
    }
    while let Some(w) = words.next() {
        let (name, inline) = match w.split_once('=') {
            Some((n, v)) if n.starts_with("--") => (n.to_string(), Some(v.to_string())),
            _ => (w.clone(), None),
        };
        let known = [
            "--shards",
            "--scripts",
            "--partition",
            "--time",
            "--cpus",
            "--mem",
        ];
        if !known.contains(&name.as_str()) {
            kept.push(w);
            continue;
        }
        let value = match inline {
            Some(v) => v,
            None => words
                .next()
                .ok_or_else(|| format!("{name}: expected a value after it"))?,
        };
        let twice = || format!("{name} given twice");
        let number = |v: &str| {
            v.parse::<u32>()
                .map_err(|_| format!("{name}: {v:?}; expected a whole number"))
        };
        match name.as_str() {
            "--shards" if shards.is_none() => *shards = Some(number(&value)?),
            "--cpus" if cpus.is_none() => *cpus = Some(number(&value)?),
            "--scripts" if scripts.is_none() => *scripts = Some(PathBuf::from(value)),
            "--partition" if partition.is_none() => *partition = Some(value),
            "--time" if time.is_none() => *time = Some(value),
            "--mem" if mem.is_none() => *mem = Some(value),
            _ => return Err(twice()),
        }
    }
    *command = kept;
    if shards.is_none() {
        return Err("slurm-script: --shards N is required".into());
    }
    if scripts.is_none() {
        return Err("slurm-script: --scripts DIR is required".into());
    }
    Ok(cli)
}

/// Prints a command-line error as one line (clap's first line, which names the argument and
/// the value, and where to read more) and returns its exit code; `--help` and `--version` print
/// as clap prints them.
fn clap_error(e: &clap::Error) -> u8 {
    use clap::error::ErrorKind;
    let code = u8::try_from(e.exit_code()).unwrap_or(2);
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        let _ = e.print();
        return code;
    }
    // clap's message: a first paragraph (the error, and for missing arguments their names on
    // the next lines), tips, then `Usage: guider CMD ...`.
    let text = e.render().to_string();
    let first: Vec<&str> = text
        .lines()
        .skip_while(|l| l.trim().is_empty())
        .take_while(|l| !l.trim().is_empty())
        .map(str::trim)
        .collect();
    let first = first.join(" ");
    let command = text
        .lines()
        .find_map(|l| l.trim().strip_prefix("Usage: "))
        .and_then(|u| {
            let mut w = u.split_whitespace();
            let (g, c) = (w.next()?, w.next()?);
            Some(if c.starts_with(['[', '<', '-']) {
                g.to_string()
            } else {
                format!("{g} {c}")
            })
        })
        .unwrap_or_else(|| "guider".to_string());
    eprintln!(
        "error: {} (see `{command} --help`)",
        first.trim_start_matches("error: ")
    );
    code
}

/// The command line `args` (the program name first, as `std::env::args` gives it) run in this
/// process as the `guider` binary runs it: the command's text on stdout, a one-line error on
/// stderr. Returns the exit code instead of exiting; a bad command line prints clap's message
/// in one line (the help for `--help`) and returns its code. The Python package's `guider.cli` is this.
pub fn run_args<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    crate::link_plugins();
    match Cli::try_parse_from(args) {
        Ok(cli) => hoisted_run(cli),
        Err(e) => clap_error(&e),
    }
}

/// Where a command writes: a folder (prepared by [`OutputDir::prepare`] and marked complete
/// when the command succeeds) or one file; the command's name, what made its outputs, and the
/// inputs the output must not be or hold.
struct Output<'a> {
    path: &'a Path,
    folder: bool,
    command: &'static str,
    key: BTreeMap<String, String>,
    inputs: Vec<&'a Path>,
}

fn output_of(command: &Command) -> Option<Output<'_>> {
    fn key(pairs: &[(&str, String)]) -> BTreeMap<String, String> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect()
    }
    let shown = |p: &Path| p.display().to_string();
    let config = |c: &Option<PathBuf>| c.as_deref().map_or("built-in".to_string(), shown);
    let folder = |path, command, key, inputs| {
        Some(Output {
            path,
            folder: true,
            command,
            key,
            inputs,
        })
    };
    let mut inputs: Vec<&Path> = Vec::new();
    match command {
        Command::Demo { out } => folder(out, "demo", BTreeMap::new(), vec![]),
        Command::Nav {
            map,
            odom,
            config: c,
            out,
        } => {
            inputs.extend(c.as_deref());
            inputs.extend([map.as_path(), odom]);
            let k = key(&[
                ("map", shown(map)),
                ("odom", shown(odom)),
                ("config", config(c)),
            ]);
            folder(out, "nav", k, inputs)
        }
        Command::Eef {
            objects,
            tcp,
            config: c,
            out,
        } => {
            inputs.extend(c.as_deref());
            inputs.extend([objects.as_path(), tcp]);
            let k = key(&[
                ("objects", shown(objects)),
                ("tcp", shown(tcp)),
                ("config", config(c)),
            ]);
            folder(out, "eef", k, inputs)
        }
        Command::Scan {
            views,
            config: c,
            out,
        } => {
            inputs.extend(c.as_deref());
            inputs.push(views);
            Some(Output {
                path: out,
                folder: false,
                command: "scan",
                key: BTreeMap::new(),
                inputs,
            })
        }
        Command::Perceive {
            rgb,
            depth,
            camera,
            pose,
            config: c,
            out,
            no_stages,
            ..
        } => {
            inputs.extend(c.as_deref());
            inputs.extend(pose.as_deref());
            inputs.extend([rgb.as_path(), depth, camera]);
            let k = key(&[
                ("rgb", shown(rgb)),
                ("depth", shown(depth)),
                ("camera", shown(camera)),
                ("pose", pose.as_deref().map_or(String::new(), shown)),
                ("config", config(c)),
                ("no_stages", no_stages.to_string()),
            ]);
            folder(out, "perceive", k, inputs)
        }
        Command::PerceptionBench {
            scenes,
            seed,
            from,
            config: c,
            out,
            stage_images,
        } => {
            inputs.extend(c.as_deref());
            inputs.extend(from.as_deref());
            let k = key(&[
                ("scenes", scenes.map_or(String::new(), |n| n.to_string())),
                ("seed", seed.to_string()),
                ("from", from.as_deref().map_or(String::new(), shown)),
                ("config", config(c)),
                ("stage_images", stage_images.to_string()),
            ]);
            folder(out, "perception-bench", k, inputs)
        }
        Command::Simulate {
            out,
            participants,
            tasks,
            seed,
            world,
            shard,
        } => {
            inputs.extend(world.as_deref());
            let mut k =
                crate::simulate::simulate_key(*participants, tasks, *seed, world.as_deref());
            k.extend(shard.map(|s| ("shard".to_string(), s.to_string())));
            folder(out, "simulate", k, inputs)
        }
        Command::Replay {
            trial,
            config: c,
            out,
            mcap,
            mcap_max_cells,
        } => {
            inputs.extend(c.as_deref());
            inputs.push(trial);
            let k = key(&[
                ("trial", shown(trial)),
                ("config", config(c)),
                (
                    "mcap",
                    mcap.then(|| mcap_max_cells.to_string()).unwrap_or_default(),
                ),
            ]);
            folder(out, "replay", k, inputs)
        }
        Command::Evaluate {
            trials,
            config: c,
            out,
            shard,
        } => {
            inputs.extend(c.as_deref());
            inputs.push(trials);
            let mut k = key(&[("trials", shown(trials)), ("config", config(c))]);
            k.extend(shard.map(|s| ("shard".to_string(), s.to_string())));
            folder(out, "evaluate", k, inputs)
        }
        Command::Merge { parts, out } => {
            inputs.extend(parts.iter().map(PathBuf::as_path));
            let names: Vec<String> = parts.iter().map(|p| shown(p)).collect();
            folder(out, "merge", key(&[("parts", names.join(","))]), inputs)
        }
        // `hoist_slurm_options` has made `scripts` present.
        Command::SlurmScript { scripts, .. } => {
            folder(scripts.as_deref()?, "slurm-script", BTreeMap::new(), inputs)
        }
        Command::Ablate {
            base,
            variants,
            trials,
            out,
            seed,
            shard,
        } => {
            inputs.extend([base.as_path(), trials]);
            inputs.extend(variants.iter().map(PathBuf::as_path));
            let names: Vec<String> = variants.iter().map(|v| shown(v)).collect();
            let k = key(&[
                ("base", shown(base)),
                ("variants", names.join(",")),
                ("trials", shown(trials)),
                ("seed", seed.to_string()),
            ]);
            let mut k = k;
            k.extend(shard.map(|s| ("shard".to_string(), s.to_string())));
            folder(out, "ablate", k, inputs)
        }
        Command::TrainForecaster {
            trials, out, test, ..
        } => {
            inputs.extend(test.as_deref());
            inputs.push(trials);
            Some(Output {
                path: out,
                folder: false,
                command: "train-forecaster",
                key: BTreeMap::new(),
                inputs,
            })
        }
        // `study` prepares its two folders itself (the trials are a cache); the rest write
        // nothing, or (`config --write`) never overwrite.
        Command::Study { .. }
        | Command::Inspect { .. }
        | Command::Check { .. }
        | Command::Plugins
        | Command::Config { .. } => None,
    }
}

fn run(cli: Cli) -> u8 {
    let result = match output_of(&cli.command) {
        None => run_command(&cli),
        Some(o) if !o.folder => refuse_file_overwriting_input(o.path, &o.inputs)
            .map_err(CliError::from)
            .and_then(|()| run_command(&cli)),
        Some(o) => OutputDir::prepare(o.path, o.command, o.key, &o.inputs, cli.force)
            .map_err(CliError::from)
            .and_then(|dir| dir.close(run_command(&cli))),
    };
    match result {
        Ok(text) => {
            print!("{text}");
            0
        }
        Err(e) => {
            eprintln!("error: {}", e.to_string().replace('\n', " "));
            2
        }
    }
}

fn run_command(cli: &Cli) -> Result<String, CliError> {
    // Progress bars go to stderr, only when it is a terminal and not `--quiet`.
    let progress = !cli.quiet && std::io::IsTerminal::is_terminal(&std::io::stderr());
    match &cli.command {
        Command::Demo { out } => commands::demo(out),
        Command::Nav {
            map,
            odom,
            config,
            out,
        } => commands::nav(map, odom, config.as_deref(), out).map(|s| {
            format!(
                "{} ticks, {} layer updates; outputs in {}\n",
                s.ticks,
                s.peaks.len(),
                out.display()
            )
        }),
        Command::Eef {
            objects,
            tcp,
            config,
            out,
        } => commands::eef(objects, tcp, config.as_deref(), out).map(|s| {
            format!(
                "{} ticks for {} objects; outputs in {}\n",
                s.rows.len(),
                s.ids.len(),
                out.display()
            )
        }),
        Command::Check { config, print_plan } => commands::check(config, *print_plan),
        Command::Scan { views, config, out } => {
            crate::scan::scan_command(views, config.as_deref(), out)
        }
        Command::Perceive {
            rgb,
            depth,
            camera,
            pose,
            config,
            out,
            timings,
            no_stages,
        } => commands::with_source(|src| {
            guider_eval::perceive::perceive_with(
                src,
                rgb,
                depth,
                camera,
                pose.as_deref(),
                config.as_deref(),
                out,
                if *no_stages {
                    guider_eval::perceive::PerceiveOutputs::OBJECTS_ONLY
                } else {
                    guider_eval::perceive::PerceiveOutputs::ALL
                },
            )
        })
        .map(|s| {
            let mut text = String::new();
            for w in &s.warnings {
                eprintln!("warning: {w}");
            }
            if *timings {
                for t in &s.stage_times {
                    eprintln!(
                        "timing: {:<28} {:>9.2} ms",
                        t.name,
                        t.total.as_secs_f64() * 1e3
                    );
                }
            }
            text += &format!(
                "{} objects; outputs in {}\n",
                s.detections.objects.len(),
                out.display()
            );
            text
        }),
        Command::Simulate {
            out,
            participants,
            tasks,
            seed,
            world,
            shard,
        } => crate::simulate::simulate(&crate::simulate::SimulateArgs {
            out,
            participants: *participants,
            tasks: tasks.clone(),
            seed: *seed,
            world: world.as_deref(),
            progress,
            shard: *shard,
        }),
        Command::PerceptionBench {
            scenes,
            seed,
            from,
            config,
            out,
            stage_images,
        } => commands::with_source(|src| {
            use guider_eval::perception_bench as bench;
            bench::perception_bench(
                src,
                &bench::BenchArgs {
                    source: match (from, scenes) {
                        (Some(dir), _) => bench::Source::From(dir),
                        (None, n) => bench::Source::Generate {
                            scenes: n.unwrap_or(0),
                            seed: *seed,
                        },
                    },
                    config: config.as_deref(),
                    out,
                    stage_images: *stage_images,
                    progress,
                },
            )
        }),
        Command::Inspect { file, config } => crate::simulate::inspect(file, config.as_deref()),
        Command::Evaluate {
            trials,
            config,
            out,
            shard,
        } => commands::with_source(|s| match shard {
            None => guider_eval::evaluate::evaluate(s, trials, config.as_deref(), out, progress),
            Some(sh) => guider_eval::evaluate::evaluate_shard(
                s,
                trials,
                config.as_deref(),
                out,
                progress,
                *sh,
            ),
        }),
        Command::Ablate {
            base,
            variants,
            trials,
            out,
            seed,
            shard,
        } => commands::with_source(|s| {
            let args = guider_eval::ablate::AblateArgs {
                base,
                variants,
                trials,
                out,
                seed: *seed,
                progress,
            };
            match shard {
                None => guider_eval::ablate::ablate(s, &args),
                Some(sh) => guider_eval::ablate::ablate_shard(s, &args, *sh),
            }
        }),
        Command::Merge { parts, out } => crate::simulate::merge(parts, out),
        Command::SlurmScript {
            shards,
            scripts,
            partition,
            time,
            cpus,
            mem,
            command,
        } => slurm_script(&crate::slurm::SlurmArgs {
            shards: shards.unwrap_or(0),
            scripts: scripts.as_deref().unwrap_or(Path::new("")),
            partition: partition.as_deref(),
            time: time.as_deref(),
            cpus: cpus.unwrap_or(2),
            mem: mem.as_deref(),
            command,
        }),
        Command::Replay {
            trial,
            config,
            out,
            mcap,
            mcap_max_cells,
        } => commands::with_source(|s| {
            let mcap = mcap.then_some(guider_eval::intent_mcap::IntentMcapOptions {
                max_cells: *mcap_max_cells,
            });
            guider_eval::replay::replay_command_with(s, trial, config.as_deref(), out, mcap)
        }),
        Command::Plugins => commands::plugins(),
        Command::Config { print, list, write } => {
            commands::config(print.as_deref(), *list, write.as_deref())
        }
        Command::TrainForecaster {
            trials,
            out,
            seed,
            epochs,
            hidden,
            components,
            horizons,
            first_participant,
            test,
        } => crate::train_forecaster::train_forecaster(&crate::train_forecaster::TrainArgs {
            trials,
            out,
            seed: *seed,
            epochs: *epochs,
            hidden: *hidden,
            components: *components,
            horizons,
            first_participant: *first_participant,
            test: test.as_deref(),
        }),
        Command::Study {
            out,
            seed,
            participants,
        } => crate::simulate::study(out, *seed, *participants, progress, cli.force),
    }
}

/// `slurm-script`: the command to shard parsed as guider parses it, and its units counted.
fn slurm_script(a: &crate::slurm::SlurmArgs<'_>) -> Result<String, CliError> {
    use crate::slurm::Sharded;
    let words = std::iter::once("guider".to_string()).chain(a.command.iter().cloned());
    let inner = Cli::try_parse_from(words).map_err(|e| {
        let text = e.render().to_string();
        let first = text
            .lines()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("")
            .trim();
        CliError::Usage(format!(
            "the command to shard: {}",
            first.trim_start_matches("error: ")
        ))
    })?;
    let job = match inner.command {
        Command::Simulate {
            out,
            participants,
            tasks,
            ..
        } => Sharded {
            name: "simulate",
            out,
            units: participants as usize * tasks.len(),
        },
        Command::Evaluate { trials, out, .. } => Sharded {
            name: "evaluate",
            out,
            units: guider_eval::evaluate::trial_files(&trials)?.len(),
        },
        Command::Ablate {
            base,
            variants,
            trials,
            out,
            ..
        } => {
            let src = commands::config_source()?;
            guider_core::load_config(&base, src.registry)?;
            let mut arms = 1;
            for v in &variants {
                arms += guider_core::load_variants(v, src.registry)?.len();
            }
            Sharded {
                name: "ablate",
                out,
                units: arms * guider_eval::evaluate::trial_files(&trials)?.len(),
            }
        }
        _ => {
            return Err(CliError::Usage(format!(
                "slurm-script shards simulate, evaluate or ablate; found `{}`",
                a.command[0]
            )))
        }
    };
    crate::slurm::write_scripts(a, &job)
}
