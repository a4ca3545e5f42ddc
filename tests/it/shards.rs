//! Issue 18, item 1: `--shard K/N` and `guider merge` give the single-process run's files byte
//! for byte (simulate, evaluate, ablate), and a merge of parts that do not make one study is
//! refused with one line and exit code 2.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Short T1 trials (images downscaled 4×) of participants 1 to 5.
pub(crate) fn five_trials(dir: &Path) {
    crate::short_trials_of(dir, &[1, 2, 3, 4, 5]);
}

/// Runs guider; returns (exit code, stdout, stderr).
fn guider(args: &[&std::ffi::OsStr]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_guider"))
        .arg("--quiet")
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Runs guider and requires success.
fn ok(args: &[&std::ffi::OsStr]) -> String {
    let (code, out, err) = guider(args);
    assert_eq!(code, 0, "guider {args:?}: {err}");
    out
}

/// Runs guider and requires exit 2 with one error line; returns that line.
fn refused(args: &[&std::ffi::OsStr]) -> String {
    let (code, _, err) = guider(args);
    assert_eq!(code, 2, "guider {args:?} should fail: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    lines[0].to_string()
}

/// Every file under `dir` but the manifests, relative, with its bytes.
fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out: Vec<(PathBuf, Vec<u8>)> = guider_eval::shard::files_under(dir)
        .unwrap()
        .into_iter()
        .filter(|f| f != Path::new("guider-run.json"))
        .map(|f| {
            let b = std::fs::read(dir.join(&f)).unwrap();
            (f, b)
        })
        .collect();
    out.sort();
    out
}

pub(crate) fn same_files(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    let names = |f: &[(PathBuf, Vec<u8>)]| f.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&fa), names(&fb), "{} vs {}", a.display(), b.display());
    for ((n, x), (_, y)) in fa.iter().zip(&fb) {
        assert!(
            x == y,
            "{} differs between {} and {}",
            n.display(),
            a.display(),
            b.display()
        );
    }
}

fn os(s: &str) -> &std::ffi::OsStr {
    s.as_ref()
}

#[test]
fn evaluate_and_ablate_shards_merge_to_the_single_process_bytes() {
    let d = crate::tmp();
    let trials = d.path().join("trials");
    five_trials(&trials);
    let p = |s: &str| d.path().join(s);

    // evaluate: one process, then 3 shards merged (given out of order).
    ok(&[
        os("evaluate"),
        trials.as_os_str(),
        os("--out"),
        p("eval").as_os_str(),
    ]);
    for k in 1..=3 {
        let out = ok(&[
            os("evaluate"),
            trials.as_os_str(),
            os("--out"),
            p(&format!("ep{k}")).as_os_str(),
            os("--shard"),
            os(&format!("{k}/3")),
        ]);
        assert!(out.starts_with(&format!("shard {k}/3: ")), "{out}");
    }
    ok(&[
        os("merge"),
        p("ep3").as_os_str(),
        p("ep1").as_os_str(),
        p("ep2").as_os_str(),
        os("--out"),
        p("eval-merged").as_os_str(),
    ]);
    same_files(&p("eval"), &p("eval-merged"));
    // Shard 1 of 3 had trials 1 and 4 (round robin over the files by name).
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("ep1/shard.json")).unwrap()).unwrap();
    assert_eq!(m["mine"], serde_json::json!(["P1_T1.mcap", "P4_T1.mcap"]));
    assert_eq!(m["units"].as_array().unwrap().len(), 5);

    // ablate: 2 variants × 5 trials, one process, then 4 shards merged.
    let base = crate::root().join("configs/guider.toml");
    let abl = crate::root().join("configs/ablations");
    let (v1, v2) = (abl.join("no-synergy.toml"), abl.join("no-motion.toml"));
    let ablate = |out: &Path, extra: &[&std::ffi::OsStr]| {
        let mut a: Vec<&std::ffi::OsStr> = vec![
            os("ablate"),
            os("--base"),
            base.as_os_str(),
            v1.as_os_str(),
            v2.as_os_str(),
            os("--trials"),
            trials.as_os_str(),
            os("--seed"),
            os("3"),
            os("--out"),
            out.as_os_str(),
        ];
        a.extend_from_slice(extra);
        ok(&a)
    };
    ablate(&p("abl"), &[]);
    for k in 1..=4 {
        ablate(
            &p(&format!("ap{k}")),
            &[os("--shard"), os(&format!("{k}/4"))],
        );
    }
    let parts: Vec<PathBuf> = (1..=4).map(|k| p(&format!("ap{k}"))).collect();
    let merge = |parts: &[PathBuf], out: &Path| {
        let mut a: Vec<&std::ffi::OsStr> = vec![os("merge")];
        a.extend(parts.iter().map(|p| p.as_os_str()));
        a.extend([os("--out"), out.as_os_str()]);
        a.into_iter().map(|s| s.to_owned()).collect::<Vec<_>>()
    };
    let run = |args: Vec<std::ffi::OsString>| {
        let a: Vec<&std::ffi::OsStr> = args.iter().map(|s| s.as_os_str()).collect();
        ok(&a)
    };
    run(merge(&parts, &p("abl-merged")));
    same_files(&p("abl"), &p("abl-merged"));
    for f in ["trials.csv", "ablation.csv", "ablation.md", "ablation.png"] {
        assert!(p("abl-merged").join(f).is_file(), "{f}");
    }

    // Refusals, one line each.
    let no = |args: Vec<std::ffi::OsString>| {
        let a: Vec<&std::ffi::OsStr> = args.iter().map(|s| s.as_os_str()).collect();
        refused(&a)
    };
    let e = no(merge(&parts[..3], &p("x1")));
    assert!(
        e.contains("shard 4/4 is missing (missing: 4; 3 part(s) given)"),
        "{e}"
    );
    let twice = [parts.clone(), vec![parts[1].clone()]].concat();
    let e = no(merge(&twice, &p("x2")));
    assert!(e.contains("shard 2/4 given twice"), "{e}");
    let e = no(merge(&[p("ep1"), parts[1].clone()], &p("x3")));
    assert!(e.contains("is not a part of the study of"), "{e}");
    // A shard of the same ablation with another bootstrap seed is another study.
    ablate(&p("ap4-seed"), &[os("--shard"), os("4/4")]);
    let m = std::fs::read_to_string(p("ap4-seed/shard.json")).unwrap();
    std::fs::write(
        p("ap4-seed/shard.json"),
        m.replace("\"seed\": \"3\"", "\"seed\": \"4\""),
    )
    .unwrap();
    let other = [parts[..3].to_vec(), vec![p("ap4-seed")]].concat();
    let e = no(merge(&other, &p("x4")));
    assert!(e.contains("(setting `seed` differs)"), "{e}");
    // An unfinished part.
    let m = std::fs::read_to_string(parts[0].join("guider-run.json")).unwrap();
    std::fs::write(
        parts[0].join("guider-run.json"),
        m.replace("\"complete\": true", "\"complete\": false"),
    )
    .unwrap();
    let e = no(merge(&parts, &p("x5")));
    assert!(e.contains("incomplete output of `guider ablate`"), "{e}");
    // Not a part.
    let e = no(merge(&[p("eval")], &p("x6")));
    assert!(e.contains("shard.json"), "{e}");
    let e = refused(&[
        os("evaluate"),
        trials.as_os_str(),
        os("--out"),
        p("x7").as_os_str(),
        os("--shard"),
        os("5/4"),
    ]);
    assert!(e.contains("expected K/N with 1 ≤ K ≤ N"), "{e}");

    // slurm-script's own options, before or after the command; each once, two of them required.
    let sl = |extra: &[&str]| {
        let mut a: Vec<&std::ffi::OsStr> = vec![
            os("slurm-script"),
            os("evaluate"),
            trials.as_os_str(),
            os("--out"),
            os("m"),
        ];
        a.extend(extra.iter().map(|s| os(s)));
        refused(&a)
    };
    let help = " (see `guider slurm-script --help`)";
    assert_eq!(
        sl(&["--scripts", "s"]),
        format!("error: slurm-script: --shards N is required{help}")
    );
    assert_eq!(
        sl(&["--shards", "2"]),
        format!("error: slurm-script: --scripts DIR is required{help}")
    );
    assert_eq!(
        sl(&["--shards", "2", "--shards=3", "--scripts", "s"]),
        format!("error: --shards given twice{help}")
    );
    assert_eq!(
        sl(&["--shards", "two", "--scripts", "s"]),
        format!("error: --shards: \"two\"; expected a whole number{help}")
    );
    let s0 = p("s0");
    let e = sl(&["--shards", "0", "--scripts", s0.to_str().unwrap()]);
    assert!(e.contains("--shards: 0; expected 1 to 100000"), "{e}");
    let s1 = p("s1");
    let e = sl(&[
        "--shards",
        "2",
        "--scripts",
        s1.to_str().unwrap(),
        "--shard",
        "1/2",
    ]);
    assert!(e.contains("the command already has --shard"), "{e}");
}

#[test]
fn simulate_shards_merge_to_the_single_process_trials() {
    let d = crate::tmp();
    let p = |s: &str| d.path().join(s);
    let sim = |out: &Path, extra: &[&str]| {
        let mut a: Vec<&std::ffi::OsStr> = vec![
            os("simulate"),
            os("--participants"),
            os("3"),
            os("--tasks"),
            os("T1"),
            os("--out"),
            out.as_os_str(),
        ];
        a.extend(extra.iter().map(|s| os(s)));
        ok(&a)
    };
    sim(&p("one"), &[]);
    sim(&p("s1"), &["--shard", "1/2"]);
    sim(&p("s2"), &["--shard", "2/2"]);
    ok(&[
        os("merge"),
        p("s1").as_os_str(),
        p("s2").as_os_str(),
        os("--out"),
        p("merged").as_os_str(),
    ]);
    same_files(&p("one"), &p("merged"));
    // Shard 1 of 2 simulated P1 and P3 only.
    let mcaps = |d: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".mcap"))
            .collect();
        v.sort();
        v
    };
    assert_eq!(mcaps(&p("s1")), ["P1_T1.mcap", "P3_T1.mcap"]);
    assert_eq!(mcaps(&p("s2")), ["P2_T1.mcap"]);
}
