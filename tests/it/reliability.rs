//! Bounded work (issue 17, item 2): an allocation the system refuses is one line and exit 2,
//! and the peak memory of the main commands (nav, eef, replay, perceive, evaluate) on ordinary
//! inputs stays within 200 MB + 20 × the size of their inputs.

use std::path::{Path, PathBuf};
use std::process::Command;

/// A free map of `side` × `side` cells as a PNG (deflate keeps it about 100 KB at 9000²) and
/// its map_server YAML, in `dir`.
fn big_free_map(dir: &Path, side: u32) -> PathBuf {
    let img = image::GrayImage::from_pixel(side, side, image::Luma([254]));
    img.save(dir.join("big.png")).unwrap();
    let yaml = dir.join("big.yaml");
    std::fs::write(
        &yaml,
        "image: big.png\nresolution: 0.05\norigin: [-10.0, -10.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
    )
    .unwrap();
    yaml
}

#[test]
fn an_allocation_the_system_refuses_is_one_line_and_exit_2() {
    let d = crate::tmp();
    // 8.1·10⁷ cells (under the 10⁸ limit): its layers need well over the 1 GB allowed below.
    let map = big_free_map(d.path(), 9000);
    let odom = d.path().join("odom.csv");
    std::fs::write(&odom, "t,x,y,vx,vy\n0,0,0,0.5,0\n1,0.5,0,0.5,0\n").unwrap();
    let o = Command::new("prlimit")
        .arg(format!("--as={}", 1u64 << 30))
        .arg(env!("CARGO_BIN_EXE_guider"))
        .args(["nav", "--map"])
        .arg(&map)
        .arg("--odom")
        .arg(&odom)
        .arg("--out")
        .arg(d.path().join("out"))
        .output()
        .expect("prlimit runs (util-linux)");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].starts_with("error: out of memory: the system refused ")
            && lines[0].contains(" bytes;"),
        "{err}"
    );
}

/// Peak resident memory (kB) of `guider ARGS`, from `/usr/bin/time -v`.
fn peak_kb(args: &[&std::ffi::OsStr]) -> u64 {
    let o = Command::new("/usr/bin/time")
        .arg("-v")
        .arg(env!("CARGO_BIN_EXE_guider"))
        .args(args)
        .output()
        .expect("/usr/bin/time runs (Debian package `time`)");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "guider {args:?}: {err}");
    err.lines()
        .find_map(|l| {
            l.trim()
                .strip_prefix("Maximum resident set size (kbytes): ")
        })
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no peak in {err}"))
}

fn size_of(paths: &[&Path]) -> u64 {
    paths
        .iter()
        .map(|p| std::fs::metadata(p).map_or(0, |m| m.len()))
        .sum()
}

#[test]
fn peak_memory_stays_within_200_mb_plus_20_times_the_input() {
    let d = crate::tmp();
    let demo = d.path().join("demo");
    let o = Command::new(env!("CARGO_BIN_EXE_guider"))
        .args(["demo", "--out"])
        .arg(&demo)
        .output()
        .unwrap();
    assert!(o.status.success());
    let i = demo.join("inputs");
    let trial = d.path().join("P1_T1.mcap");
    let world = guider_sim::defaults::warehouse().unwrap();
    let task = guider_sim::defaults::task("T1").unwrap();
    let style = guider_sim::Style::participant(1, 0).unwrap();
    let t = guider_sim::simulate(&world, &task, &style, 1, 0).unwrap();
    guider::record::write_trial(&t, &trial).unwrap();
    let out = |n: &str| d.path().join(n).into_os_string();
    let cases: Vec<(&str, Vec<std::ffi::OsString>, u64)> = vec![
        (
            "nav",
            vec![
                "nav".into(),
                "--map".into(),
                i.join("warehouse.yaml").into(),
                "--odom".into(),
                i.join("odom.csv").into(),
                "--out".into(),
                out("nav"),
            ],
            size_of(&[&i.join("warehouse.png"), &i.join("odom.csv")]),
        ),
        (
            "eef",
            vec![
                "eef".into(),
                "--objects".into(),
                i.join("objects.json").into(),
                "--tcp".into(),
                i.join("tcp.csv").into(),
                "--out".into(),
                out("eef"),
            ],
            size_of(&[&i.join("objects.json"), &i.join("tcp.csv")]),
        ),
        (
            "replay",
            vec![
                "replay".into(),
                trial.clone().into(),
                "--out".into(),
                out("replay"),
            ],
            size_of(&[&trial]),
        ),
    ];
    let scene = crate::bad_inputs::fixtures().dir.join("bench/scenes/s0000");
    let files = ["rgb.png", "depth.png", "camera.yaml", "pose.json"].map(|f| scene.join(f));
    let mut cases = cases;
    cases.push((
        "perceive",
        vec![
            "perceive".into(),
            "--rgb".into(),
            files[0].clone().into(),
            "--depth".into(),
            files[1].clone().into(),
            "--camera".into(),
            files[2].clone().into(),
            "--pose".into(),
            files[3].clone().into(),
            "--out".into(),
            out("perceive"),
        ],
        size_of(&files.iter().map(PathBuf::as_path).collect::<Vec<_>>()),
    ));
    let trials = d.path().join("trials");
    std::fs::create_dir(&trials).unwrap();
    std::fs::copy(&trial, trials.join("P1_T1.mcap")).unwrap();
    cases.push((
        "evaluate",
        vec![
            "evaluate".into(),
            trials.clone().into(),
            "--out".into(),
            out("evaluate"),
        ],
        size_of(&[&trial]),
    ));
    for (name, args, input) in cases {
        let args: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
        let peak = peak_kb(&args) * 1024;
        let budget = 200 * 1024 * 1024 + 20 * input;
        assert!(
            peak <= budget,
            "{name}: peak {} MB over the budget {} MB (input {} KB)",
            peak >> 20,
            budget >> 20,
            input >> 10
        );
    }
}
