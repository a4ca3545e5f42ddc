//! Issue 18, item 4: `guider slurm-script` on a real Slurm. A single-node cluster on localhost
//! (Debian's `slurm-wlm` and `munge`; `scripts/slurm_local.sh` writes its own slurm.conf, munge
//! key and spool folders into a temporary folder and starts munged, slurmctld and slurmd) runs a
//! small ablation (2 variants × 5 trials) as 4 shards through the generated `submit.sh`; the
//! merge job's files equal a single-process run byte for byte.
//!
//! Needs root (the cluster's SlurmUser) and the two packages; `.ci/run` installs them and sets
//! `GUIDER_REQUIRE_SLURM=1`, which makes a machine without them, or a cluster that does not
//! start, a failure. Elsewhere the test skips with the reason printed. It never passes without
//! Slurm having run the jobs.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// The cluster: stopped (its daemons killed by their recorded pids) when dropped, also when an
/// assertion fails.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
}

impl Cluster {
    fn start(dir: &Path) -> Self {
        let o = Command::new("bash")
            .arg(crate::root().join("scripts/slurm_local.sh"))
            .arg("start")
            .arg(dir)
            .output()
            .unwrap();
        let c = Cluster {
            dir: dir.to_path_buf(),
            conf: dir.join("slurm.conf"),
        };
        assert!(
            o.status.success(),
            "the local cluster did not start: {}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
        c
    }

    /// A Slurm client command run against this cluster.
    fn client(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let _ = Command::new("bash")
            .arg(crate::root().join("scripts/slurm_local.sh"))
            .arg("stop")
            .arg(&self.dir)
            .output();
    }
}

/// Whether this machine can run the cluster; else why not.
fn available() -> Result<(), String> {
    for b in [
        "munged",
        "mungekey",
        "slurmctld",
        "slurmd",
        "sbatch",
        "squeue",
    ] {
        let found = Command::new("sh")
            .args(["-c", &format!("command -v {b}")])
            .output()
            .is_ok_and(|o| o.status.success());
        if !found {
            return Err(format!(
                "{b} not found: install Debian's slurm-wlm and munge (`apt-get install slurm-wlm munge`; .ci/run does)"
            ));
        }
    }
    let uid = Command::new("id").arg("-u").output().unwrap();
    if String::from_utf8_lossy(&uid.stdout).trim() != "0" {
        return Err("the local cluster runs its daemons as root (SlurmUser=root)".into());
    }
    Ok(())
}

/// `scontrol show job ID` as key=value pairs (the first record).
fn job_fields(c: &Cluster, id: &str) -> std::collections::BTreeMap<String, String> {
    let o = c
        .client("scontrol")
        .args(["show", "job", "-o", id])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    text.lines()
        .next()
        .unwrap_or("")
        .split_whitespace()
        .filter_map(|kv| kv.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

#[test]
fn a_sharded_ablation_on_a_local_slurm_cluster_merges_to_the_single_process_bytes() {
    if let Err(why) = available() {
        assert_ne!(
            std::env::var("GUIDER_REQUIRE_SLURM").as_deref(),
            Ok("1"),
            "GUIDER_REQUIRE_SLURM=1 and no Slurm: {why}"
        );
        eprintln!("skipped: {why} (GUIDER_REQUIRE_SLURM=1 makes this a failure)");
        return;
    }
    // munged needs every folder above its socket world-executable, and the socket path short.
    let d = tempfile::Builder::new()
        .prefix("gs")
        .tempdir_in("/tmp")
        .unwrap();
    let p = |s: &str| d.path().join(s);
    let trials = p("trials");
    crate::shards::five_trials(&trials);
    let base = crate::root().join("configs/guider.toml");
    let abl = crate::root().join("configs/ablations");
    let (v1, v2) = (abl.join("no-synergy.toml"), abl.join("no-motion.toml"));
    let bin = env!("CARGO_BIN_EXE_guider");
    let ablate_args = |out: &Path| -> Vec<std::ffi::OsString> {
        [
            "ablate".as_ref(),
            "--base".as_ref(),
            base.as_os_str(),
            v1.as_os_str(),
            v2.as_os_str(),
            "--trials".as_ref(),
            trials.as_os_str(),
            "--seed".as_ref(),
            "3".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ]
        .iter()
        .map(|s: &&std::ffi::OsStr| s.to_os_string())
        .collect()
    };
    let o = Command::new(bin)
        .arg("--quiet")
        .args(ablate_args(&p("single")))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let cluster = Cluster::start(&p("cluster"));
    // The spelling: slurm-script's options after the command they shard.
    let o = Command::new(bin)
        .arg("slurm-script")
        .args(ablate_args(&p("merged")))
        .args(["--shards", "4", "--cpus", "1", "--mem", "1000M"])
        .arg("--scripts")
        .arg(p("jobs"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.starts_with("4 shards of `guider ablate` (15 units"),
        "{said}"
    );
    let array = std::fs::read_to_string(p("jobs/array.sbatch")).unwrap();
    assert!(array.contains("#SBATCH --array=1-4\n"), "{array}");
    assert!(array.contains("--shard \"$k/4\""), "{array}");

    let o = cluster
        .client("bash")
        .arg(p("jobs/submit.sh"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // "array job A (4 tasks), merge job M"
    let said = String::from_utf8_lossy(&o.stdout).to_string();
    let words: Vec<&str> = said.split_whitespace().collect();
    let (a, m) = (words[2].to_string(), words[7].to_string());
    assert_eq!(said, format!("array job {a} (4 tasks), merge job {m}\n"));

    // Wait until neither job is queued or running (squeue exits non-zero once they are purged).
    let deadline = Instant::now() + Duration::from_secs(900);
    loop {
        let o = cluster
            .client("squeue")
            .args(["-h", "-j", &format!("{a},{m}")])
            .output()
            .unwrap();
        if !o.status.success() || o.stdout.iter().all(|b| b.is_ascii_whitespace()) {
            break;
        }
        if Instant::now() >= deadline {
            let show = cluster
                .client("scontrol")
                .args(["show", "job"])
                .output()
                .unwrap();
            panic!(
                "the jobs did not finish in 15 minutes:\n{}\nscontrol show job:\n{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&show.stdout)
            );
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    let log = |f: &str| std::fs::read_to_string(p("jobs/logs").join(f)).unwrap_or_default();
    let merge = job_fields(&cluster, &m);
    assert_eq!(
        merge.get("JobState").map(String::as_str),
        Some("COMPLETED"),
        "merge job {m}: {merge:?}\nmerge.out: {}\nshard-1.out: {}",
        log("merge.out"),
        log("shard-1.out")
    );
    assert!(
        log("merge.out").contains("merged 4 parts of `guider ablate`"),
        "{}",
        log("merge.out")
    );
    crate::shards::same_files(&p("single"), &p("merged"));

    // Four array tasks of one array job, each a distinct task id, each ended before the merge
    // started (afterok).
    let mut tasks = std::collections::BTreeSet::new();
    for k in 1..=4 {
        let text = std::fs::read_to_string(p(&format!("jobs/parts/{k}/shard.json"))).unwrap();
        let s: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(s["shard"], k, "{text}");
        assert_eq!(s["slurm"]["SLURM_ARRAY_JOB_ID"], a.as_str(), "{text}");
        let task = s["slurm"]["SLURM_ARRAY_TASK_ID"]
            .as_str()
            .unwrap()
            .to_string();
        assert_eq!(task, k.to_string(), "{text}");
        tasks.insert(task);
        let job = s["slurm"]["SLURM_JOB_ID"].as_str().unwrap().to_string();
        let f = job_fields(&cluster, &job);
        assert_eq!(
            f.get("JobState").map(String::as_str),
            Some("COMPLETED"),
            "{f:?}"
        );
        // Slurm's times are ISO 8601 to the second: they order as text.
        assert!(
            f["EndTime"] <= merge["StartTime"],
            "task {k} ended {} after the merge started {}",
            f["EndTime"],
            merge["StartTime"]
        );
    }
    assert_eq!(tasks.len(), 4);
    drop(cluster);
}
