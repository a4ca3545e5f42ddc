//! `guider slurm-script --shards N --scripts DIR [--partition P --time T --cpus C --mem M]
//! (simulate|evaluate|ablate) ARGS...` (issue 18, item 3): the scripts that run a command as N
//! shards on a Slurm cluster and merge them, using Slurm for what it does (a job array, a
//! dependency) rather than a scheduler of guider's own.
//!
//! It writes, into DIR:
//! - `array.sbatch`: a job array `--array=1-N`; task `$SLURM_ARRAY_TASK_ID` runs the command with
//!   `--shard $SLURM_ARRAY_TASK_ID/N --out DIR/parts/$SLURM_ARRAY_TASK_ID`;
//! - `merge.sbatch`: `guider merge DIR/parts/1 ... DIR/parts/N --out OUT` (the command's own
//!   `--out`);
//! - `submit.sh`: `sbatch --parsable array.sbatch`, then `sbatch --dependency=afterok:<array>
//!   merge.sbatch`, so that the merge runs once every array task has succeeded.
//!
//! Every job runs in the folder `slurm-script` ran in (`--chdir`), so the command's relative
//! paths mean what they meant there, with the same `guider` binary (its absolute path). The
//! default time limit and memory come from the cost of one unit measured on the reference
//! machine (docs/cluster.md), with a margin.

use std::path::{Path, PathBuf};

use crate::commands::CliError;

/// What `slurm-script` was asked for.
#[derive(Debug, Clone)]
pub struct SlurmArgs<'a> {
    /// Number of shards (array tasks).
    pub shards: u32,
    /// Folder for the scripts, the parts (`parts/K`) and the logs (`logs/`).
    pub scripts: &'a Path,
    /// Slurm partition.
    pub partition: Option<&'a str>,
    /// Time limit per array task (Slurm's syntax).
    pub time: Option<&'a str>,
    /// CPUs per array task.
    pub cpus: u32,
    /// Memory per array task (Slurm's syntax).
    pub mem: Option<&'a str>,
    /// The command to shard and its arguments (without the program name).
    pub command: &'a [String],
}

/// The command being sharded, as [`crate::cli`] parsed it.
#[derive(Debug, Clone)]
pub struct Sharded {
    /// `simulate`, `evaluate` or `ablate`.
    pub name: &'static str,
    /// Its `--out`: where the merge writes.
    pub out: PathBuf,
    /// How many units it has ([`guider_eval::shard`]).
    pub units: usize,
}

/// Seconds of one unit on one core of the reference machine, release build (docs/cluster.md,
/// "Sizing"; docs/performance.md): simulating one study trial (T1–T5 on average), evaluating
/// one (GUIDER, its readouts and the baselines), replaying one (config, trial) pair of an
/// ablation (a perceiving config pays its perception once per trial, shared).
pub fn seconds_per_unit(command: &str) -> f64 {
    match command {
        "simulate" => 1.0,
        "evaluate" => 3.0,
        _ => 0.3,
    }
}

/// Peak memory of one shard process on the reference machine, in MiB, with a margin
/// (docs/cluster.md): the largest of the three commands, which read one trial per worker
/// thread at a time.
pub const DEFAULT_MEM_MIB: u64 = 2048;

/// The default time limit of an array task: four times the measured cost of its units on
/// `cpus` cores (at least 10 minutes), as `D-HH:MM:SS`.
pub fn default_time(command: &str, units: usize, shards: u32, cpus: u32) -> String {
    let per_shard = units.div_ceil(shards.max(1) as usize) as f64;
    let secs = (4.0 * per_shard * seconds_per_unit(command) / f64::from(cpus.max(1))).max(600.0);
    let s = secs.ceil() as u64;
    format!(
        "{}-{:02}:{:02}:{:02}",
        s / 86_400,
        s / 3600 % 24,
        s / 60 % 60,
        s % 60
    )
}

/// A word for a POSIX shell, single-quoted when it needs to be.
pub fn shell_quote(s: &str) -> String {
    if !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-_./=:,+@%".contains(&b))
    {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// `args` without their `--out` (either `--out X` or `--out=X`).
fn without_out(args: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut skip = false;
    for a in args {
        if skip {
            skip = false;
        } else if a == "--out" {
            skip = true;
        } else if !a.starts_with("--out=") {
            out.push(a.clone());
        }
    }
    out
}

/// Writes the three scripts; returns what to run.
pub fn write_scripts(a: &SlurmArgs<'_>, job: &Sharded) -> Result<String, CliError> {
    if a.shards == 0 || a.shards > guider_eval::shard::MAX_SHARDS {
        return Err(CliError::Usage(format!(
            "--shards: {}; expected 1 to {}",
            a.shards,
            guider_eval::shard::MAX_SHARDS
        )));
    }
    if a.cpus == 0 {
        return Err(CliError::Usage("--cpus: 0; expected at least 1".into()));
    }
    if a.command
        .iter()
        .any(|w| w == "--shard" || w.starts_with("--shard="))
    {
        return Err(CliError::Usage(
            "the command already has --shard; slurm-script adds it to each array task".into(),
        ));
    }
    let cwd = std::env::current_dir()
        .map_err(|e| CliError::Usage(format!("cannot read the working folder: {e}")))?;
    let scripts = cwd.join(a.scripts);
    let exe = std::env::current_exe()
        .map_err(|e| CliError::Usage(format!("cannot find the guider binary: {e}")))?;
    let n = a.shards;
    let q = |p: &Path| shell_quote(&p.display().to_string());
    let time = a.time.map_or_else(
        || default_time(job.name, job.units, n, a.cpus),
        str::to_string,
    );
    let mem = a
        .mem
        .map_or_else(|| format!("{DEFAULT_MEM_MIB}M"), str::to_string);
    let header = |name: &str, log: &str| {
        let mut h = format!(
            "#!/bin/bash\n# Written by `guider slurm-script`: see docs/cluster.md.\n#SBATCH --job-name={}\n#SBATCH --chdir={}\n#SBATCH --output={}\n#SBATCH --cpus-per-task={}\n#SBATCH --mem={}\n#SBATCH --time={}\n",
            shell_quote(name),
            q(&cwd),
            q(&scripts.join("logs").join(log)),
            a.cpus,
            shell_quote(&mem),
            shell_quote(&time),
        );
        if let Some(p) = a.partition {
            h += &format!("#SBATCH --partition={}\n", shell_quote(p));
        }
        h
    };
    let args: Vec<String> = without_out(a.command)
        .iter()
        .map(|w| shell_quote(w))
        .collect();
    let mut array = header(&format!("guider-{}", job.name), "shard-%a.out");
    array += &format!("#SBATCH --array=1-{n}\n");
    array += &format!(
        "set -euo pipefail\n# One shard per array task; the worker threads are the task's CPUs.\nexport RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-1}}\"\nk=\"$SLURM_ARRAY_TASK_ID\"\nexec {} --quiet {} --shard \"$k/{n}\" --out {}/\"$k\"\n",
        q(&exe),
        args.join(" "),
        q(&scripts.join("parts")),
    );
    let parts: Vec<String> = (1..=n)
        .map(|k| q(&scripts.join("parts").join(k.to_string())))
        .collect();
    let mut merge = header(&format!("guider-{}-merge", job.name), "merge.out");
    merge += &format!(
        "set -euo pipefail\nexec {} --quiet merge {} --out {}\n",
        q(&exe),
        parts.join(" "),
        q(&cwd.join(&job.out)),
    );
    let submit = format!(
        "#!/bin/bash\n# Written by `guider slurm-script`: submits the job array of {n} shards, then the merge job,\n# which starts once every array task has succeeded (afterok). See docs/cluster.md.\nset -euo pipefail\nhere=\"$(cd \"$(dirname \"$0\")\" && pwd)\"\narray=\"$(sbatch --parsable \"$here/array.sbatch\")\"\narray=\"${{array%%;*}}\"\nmerge=\"$(sbatch --parsable --kill-on-invalid-dep=yes --dependency=afterok:\"$array\" \"$here/merge.sbatch\")\"\nmerge=\"${{merge%%;*}}\"\necho \"array job $array ({n} tasks), merge job $merge\"\n"
    );
    std::fs::create_dir_all(scripts.join("logs"))
        .map_err(crate::commands::out_err(&scripts.join("logs")))?;
    for (name, text) in [
        ("array.sbatch", &array),
        ("merge.sbatch", &merge),
        ("submit.sh", &submit),
    ] {
        let p = scripts.join(name);
        guider_bag::atomic::write(&p, text).map_err(crate::commands::out_err(&p))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755))
                .map_err(crate::commands::out_err(&p))?;
        }
    }
    Ok(format!(
        "{n} shards of `guider {}` ({} units, time limit {time}, {} CPUs, {mem} each); submit with: {}\n",
        job.name,
        job.units,
        a.cpus,
        q(&scripts.join("submit.sh"))
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_time_is_four_times_the_measured_cost_and_at_least_ten_minutes() {
        // 25 trials over 4 shards: 7 per shard × 3 s × 4 / 2 CPUs = 42 s → the 10-minute floor.
        assert_eq!(default_time("evaluate", 25, 4, 2), "0-00:10:00");
        // 10⁵ pairs over 10 shards: 10⁴ × 0.3 s × 4 / 1 CPU = 12 000 s.
        assert_eq!(default_time("ablate", 100_000, 10, 1), "0-03:20:00");
        // Days: 10⁶ trials in one task, 4·10⁶ s.
        assert_eq!(default_time("simulate", 1_000_000, 1, 1), "46-07:06:40");
    }

    #[test]
    fn words_are_quoted_for_the_shell_only_when_needed() {
        assert_eq!(shell_quote("configs/guider.toml"), "configs/guider.toml");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
        assert_eq!(shell_quote(""), "''");
        assert_eq!(shell_quote("$HOME"), "'$HOME'");
    }

    #[test]
    fn the_out_argument_is_removed_in_both_spellings() {
        let a: Vec<String> = ["evaluate", "t", "--out", "o", "--config=c", "--out=p"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        assert_eq!(without_out(&a), ["evaluate", "t", "--config=c"]);
    }
}
