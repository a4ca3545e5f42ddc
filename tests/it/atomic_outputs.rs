//! Outputs appear whole or not at all (issue 17, item 1, first part): a recording written on a
//! full disk leaves no truncated `.mcap` that looks like one, and two units never write one
//! file. The disk is a real one that fills up: a small tmpfs in a mount namespace of the test's
//! own (`unshare -m`, as tests/it/installed.rs; `GUIDER_SKIP_UNSHARE=1` skips it where that is
//! refused).

use std::process::Command;

/// `guider simulate` on a 2 MB disk: one trial of T1 is about 1.7 MB, so of two participants'
/// trials at most one fits. The command fails with one line, and what it leaves is only
/// complete files: no `.partial`, every `.mcap` a recording `guider inspect` reads.
#[test]
fn simulate_on_a_full_disk_fails_in_one_line_and_leaves_only_complete_recordings() {
    if std::env::var("GUIDER_SKIP_UNSHARE").as_deref() == Ok("1") {
        eprintln!("skipped: GUIDER_SKIP_UNSHARE=1");
        return;
    }
    let d = crate::tmp();
    let script = r#"set -u
mount -t tmpfs -o size=2m guider-full "$DISK" || exit 99
"$G" --quiet simulate --out "$DISK/sim" --participants 2 --tasks T1 2> "$LOG"
echo "rc=$?"
for f in "$DISK"/sim/*; do echo "file $(basename "$f")"; done
for f in "$DISK"/sim/*.mcap; do
  [ -e "$f" ] || continue
  "$G" inspect "$f" > /dev/null 2>&1 && echo "reads $(basename "$f")" || echo "refused $(basename "$f")"
done
"#;
    let disk = d.path().join("disk");
    std::fs::create_dir(&disk).unwrap();
    let log = d.path().join("stderr.txt");
    let o = Command::new("unshare")
        .args(["-m", "--propagation", "private", "sh", "-c", script])
        .env("G", env!("CARGO_BIN_EXE_guider"))
        .env("DISK", &disk)
        .env("LOG", &log)
        .output()
        .expect("unshare runs (util-linux)");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{}\n{out}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = std::fs::read_to_string(&log).unwrap();
    assert!(out.contains("rc=2"), "{out}\n{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: ") && err.contains(".mcap"), "{err}");
    let files: Vec<&str> = out
        .lines()
        .filter_map(|l| l.strip_prefix("file "))
        .collect();
    assert!(
        files.iter().all(|f| !f.ends_with(".partial")),
        "a partial file is left: {files:?}"
    );
    let mcaps: Vec<&&str> = files.iter().filter(|f| f.ends_with(".mcap")).collect();
    assert!(mcaps.len() < 2, "both trials fit on a 2 MB disk? {files:?}");
    for m in mcaps {
        assert!(
            out.contains(&format!("reads {m}")),
            "{m} is not a complete recording:\n{out}"
        );
    }
}

/// A task given twice would have two threads write one `P<k>_<task>.mcap`: refused before any
/// work, in one line.
#[test]
fn simulate_refuses_a_task_given_twice_before_writing_anything() {
    let d = crate::tmp();
    let out = d.path().join("sim");
    let o = Command::new(env!("CARGO_BIN_EXE_guider"))
        .args([
            "simulate",
            "--participants",
            "1",
            "--tasks",
            "T1,T2,T1",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        err.trim_end(),
        "error: --tasks: T1 given twice; each task is simulated once per participant (P<k>_T1.mcap)"
    );
    assert!(!out.exists());
}

/// `guider replay` into a folder on a disk with room for half of its `timeline.csv`: it fails
/// in one line, leaves no `.partial`, and any output it leaves equals, byte for byte, the same
/// file of a run on a disk with room.
#[test]
fn replay_on_a_full_disk_leaves_no_truncated_timeline() {
    if std::env::var("GUIDER_SKIP_UNSHARE").as_deref() == Ok("1") {
        eprintln!("skipped: GUIDER_SKIP_UNSHARE=1");
        return;
    }
    let d = crate::tmp();
    let trial = d.path().join("P5_T1.mcap");
    let world = guider_sim::defaults::warehouse().unwrap();
    let task = guider_sim::defaults::task("T1").unwrap();
    let cfg = guider_sim::SimConfig {
        image_downscale: 4,
        ..Default::default()
    };
    let style = guider_sim::Style::participant(5, 0).unwrap();
    let t = guider_sim::simulate_with(&world, &task, &style, 5, 0, &cfg).unwrap();
    guider::record::write_trial(&t, &trial).unwrap();
    let full = d.path().join("full");
    let o = Command::new(env!("CARGO_BIN_EXE_guider"))
        .arg("replay")
        .arg(&trial)
        .arg("--out")
        .arg(&full)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let size = std::fs::metadata(full.join("timeline.csv")).unwrap().len();
    assert!(size > 64 * 1024, "timeline.csv is {size} bytes");

    let disk = d.path().join("disk");
    std::fs::create_dir(&disk).unwrap();
    let log = d.path().join("stderr.txt");
    let script = r#"set -u
mount -t tmpfs -o size="$SIZE" guider-full "$DISK" || exit 99
"$G" replay "$TRIAL" --out "$DISK/out" 2> "$LOG"
echo "rc=$?"
for f in "$DISK"/out/*; do [ -e "$f" ] && echo "file $(basename "$f") $(md5sum < "$f" | cut -c1-32)"; done
if [ ! -e "$DISK/out" ] || grep -q '"complete": false' "$DISK/out/guider-run.json"; then echo "not-complete"; fi
exit 0
"#;
    let o = Command::new("unshare")
        .args(["-m", "--propagation", "private", "sh", "-c", script])
        .env("G", env!("CARGO_BIN_EXE_guider"))
        .env("DISK", &disk)
        .env("LOG", &log)
        .env("TRIAL", &trial)
        .env("SIZE", (size / 2).to_string())
        .output()
        .expect("unshare runs (util-linux)");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{}\n{out}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = std::fs::read_to_string(&log).unwrap();
    assert!(out.contains("rc=2"), "{out}\n{err}");
    // The folder is gone (nothing was written) or says its run did not finish.
    assert!(out.contains("not-complete"), "{out}");
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error: ")).collect();
    assert_eq!(errors.len(), 1, "{err}");
    for line in out.lines().filter_map(|l| l.strip_prefix("file ")) {
        let (name, sum) = line.split_once(' ').unwrap();
        assert!(!name.ends_with(".partial"), "a partial file is left: {out}");
        if name == "guider-run.json" {
            // The failed run's manifest, which must say so (checked below).
            continue;
        }
        let want = Command::new("sh")
            .arg("-c")
            .arg(format!(
                "md5sum < '{}' | cut -c1-32",
                full.join(name).display()
            ))
            .output()
            .unwrap();
        assert_eq!(
            sum,
            String::from_utf8_lossy(&want.stdout).trim(),
            "{name} differs from the complete run's"
        );
    }
}

/// Every command that writes a folder, on disks of several sizes: each either succeeds with
/// exactly the complete run's files, or fails in one `error:` line and leaves only files that
/// equal the complete run's byte for byte (or no folder), never a `.partial`, and a manifest, if
/// any, that says `"complete": false`.
#[test]
fn every_command_on_a_full_disk_leaves_only_complete_files() {
    if std::env::var("GUIDER_SKIP_UNSHARE").as_deref() == Ok("1") {
        eprintln!("skipped: GUIDER_SKIP_UNSHARE=1");
        return;
    }
    let d = crate::tmp();
    let g = env!("CARGO_BIN_EXE_guider");
    // Inputs, on the ordinary disk: the bad-input corpus's fixtures (the demo's inputs, a
    // folder holding a short simulated T1 trial, a rendered tabletop scene).
    let f = crate::bad_inputs::fixtures();
    let i = f.dir.join("demo/inputs");
    let trials = f.dir.join("trials");
    let scene = f.dir.join("bench/scenes/s0000");
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    // A part of a sharded evaluate (one shard of one), for `merge`.
    let part = d.path().join("part");
    let o = Command::new(g)
        .args(["--quiet", "evaluate"])
        .arg(&trials)
        .args(["--shard", "1/1", "--out"])
        .arg(&part)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let root = crate::root();
    let commands: Vec<(&str, Vec<String>)> = vec![
        ("demo", vec!["demo".into()]),
        (
            "perception-bench",
            vec!["perception-bench".into(), "--scenes".into(), "1".into()],
        ),
        (
            "ablate",
            vec![
                "ablate".into(),
                "--base".into(),
                s(&root.join("configs/guider.toml")),
                s(&root.join("configs/ablations/no-synergy.toml")),
                "--trials".into(),
                s(&trials),
            ],
        ),
        ("merge", vec!["merge".into(), s(&part)]),
        (
            "scan",
            vec!["scan".into(), "--views".into(), s(&f.dir.join("views"))],
        ),
        (
            "study",
            vec!["study".into(), "--participants".into(), "1".into()],
        ),
        (
            "nav",
            vec![
                "nav".into(),
                "--map".into(),
                s(&i.join("warehouse.yaml")),
                "--odom".into(),
                s(&i.join("odom.csv")),
            ],
        ),
        (
            "eef",
            vec![
                "eef".into(),
                "--objects".into(),
                s(&i.join("objects.json")),
                "--tcp".into(),
                s(&i.join("tcp.csv")),
            ],
        ),
        (
            "replay",
            vec!["replay".into(), s(&trials.join("P1_T1.mcap"))],
        ),
        ("evaluate", vec!["evaluate".into(), s(&trials)]),
        (
            "perceive",
            vec![
                "perceive".into(),
                "--rgb".into(),
                s(&scene.join("rgb.png")),
                "--depth".into(),
                s(&scene.join("depth.png")),
                "--camera".into(),
                s(&scene.join("camera.yaml")),
                "--pose".into(),
                s(&scene.join("pose.json")),
            ],
        ),
    ];
    let script = r#"set -u
# $1: the tmpfs size; the rest: the command (its --out is added).
size="$1"; shift
mount -t tmpfs -o size="$size" guider-full "$DISK" || exit 99
"$G" --quiet "$@" --out "$DISK/out" 2> "$LOG"
echo "rc=$?"
if [ -f "$DISK/out" ]; then
  echo "file ./ $(md5sum < "$DISK/out" | cut -c1-32) $(wc -l < "$DISK/out")"
elif [ -e "$DISK/out" ]; then
  (cd "$DISK/out" && find . -type f | sort | while read -r f; do echo "file $f $(md5sum < "$f" | cut -c1-32) $(wc -l < "$f")"; done)
  find "$DISK/out" -name guider-run.json -exec grep -l '"complete": false' {} + 2>/dev/null | grep -q . && echo "marked-incomplete"
fi
exit 0
"#;
    for (name, args) in &commands {
        // The complete run, on the ordinary disk.
        let full = d.path().join(format!("full-{name}"));
        let o = Command::new(g)
            .args(args)
            .arg("--out")
            .arg(&full)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let mut failures = 0;
        for size in ["8k", "64k", "512k"] {
            let disk = d.path().join(format!("disk-{name}-{size}"));
            std::fs::create_dir(&disk).unwrap();
            let log = d.path().join(format!("log-{name}-{size}"));
            let o = Command::new("unshare")
                .args([
                    "-m",
                    "--propagation",
                    "private",
                    "sh",
                    "-c",
                    script,
                    "sh",
                    size,
                ])
                .args(args)
                .env("G", g)
                .env("DISK", &disk)
                .env("LOG", &log)
                .output()
                .expect("unshare runs (util-linux)");
            let out = String::from_utf8_lossy(&o.stdout).into_owned();
            assert!(
                o.status.success(),
                "{name} {size}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let err = std::fs::read_to_string(&log).unwrap();
            let failed = !out.contains("rc=0");
            failures += usize::from(failed);
            if failed {
                let errors = err.lines().filter(|l| l.starts_with("error: ")).count();
                assert_eq!(errors, 1, "{name} {size}: {err}");
                assert!(!err.contains("panicked"), "{name} {size}: {err}");
            }
            let mut files = 0;
            for line in out.lines().filter_map(|l| l.strip_prefix("file ./")) {
                let mut w = line.rsplitn(3, ' ');
                let (lines, sum, file) = (w.next().unwrap(), w.next().unwrap(), w.next().unwrap());
                assert!(
                    !file.ends_with(".partial"),
                    "{name} {size}: {file} left: {out}"
                );
                // The manifests (study writes one per folder) say what finished; the files
                // beside them are what is checked.
                if file == "guider-run.json" || file.ends_with("/guider-run.json") {
                    continue;
                }
                files += 1;
                // A command that writes one file (scan): `file` is empty.
                let complete = if file.is_empty() {
                    full.clone()
                } else {
                    full.join(file)
                };
                let of_complete = |what: &str| {
                    let o = Command::new("sh")
                        .arg("-c")
                        .arg(what.replace("FILE", &format!("'{}'", complete.display())))
                        .output()
                        .unwrap();
                    String::from_utf8_lossy(&o.stdout).trim().to_string()
                };
                // perception-bench's timings (timings.csv, and the stage-time table of
                // summary.md) are measurements, other on every run: there, a file is
                // complete when it has the complete run's lines.
                let timed = *name == "perception-bench"
                    && (file.ends_with("timings.csv") || file.ends_with("summary.md"));
                if timed {
                    assert_eq!(
                        lines,
                        of_complete("wc -l < FILE"),
                        "{name} {size}: {file} has other lines than the complete run's"
                    );
                } else {
                    assert_eq!(
                        sum,
                        of_complete("md5sum < FILE | cut -c1-32"),
                        "{name} {size}: {file} differs from the complete run's"
                    );
                }
            }
            if failed && files > 0 {
                assert!(out.contains("marked-incomplete"), "{name} {size}: {out}");
            }
        }
        // The smallest disk is too small for every command: the failure path was taken.
        assert!(failures > 0, "{name} fits in 8 KB?");
    }
}
