//! The binary: exit codes and one-line messages naming the file, the line and what was expected.

use std::path::Path;
use std::process::Command;

fn guider(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_guider"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

fn one_line_error(stderr: &str, wants: &[&str]) {
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "expected one line, got {stderr:?}");
    for w in wants {
        assert!(lines[0].contains(w), "`{}` lacks `{w}`", lines[0]);
    }
    assert!(!stderr.contains("panicked"));
}

#[test]
fn check_accepts_the_default_and_prints_the_plan() {
    let cfg = crate::root().join("configs/guider.toml");
    let (code, out, _) = guider(&["check", cfg.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(out.contains("ok (26 stages)"), "{out}");
    let (code, out, _) = guider(&["check", cfg.to_str().unwrap(), "--print-plan"]);
    assert_eq!(code, 0);
    assert!(
        out.contains("1. base (nav.base_layer) on `nav_update`"),
        "{out}"
    );
    assert!(
        out.contains("input layers <- base, motion, synergy"),
        "{out}"
    );
}

#[test]
fn check_rejects_with_exit_2_and_one_line() {
    let cfg = crate::root().join("tests/cases/invalid-unknown-key.toml");
    let (code, _, err) = guider(&["check", cfg.to_str().unwrap()]);
    assert_eq!(code, 2);
    one_line_error(&err, &["invalid-unknown-key.toml:4", "r_sin"]);
    let (code, _, err) = guider(&["check", "/nonexistent/guider.toml"]);
    assert_eq!(code, 2);
    one_line_error(&err, &["/nonexistent/guider.toml", "cannot read"]);
}

#[test]
fn plugins_lists_every_plugin_with_parameters() {
    let (code, out, _) = guider(&["plugins"]);
    assert_eq!(code, 0);
    for w in [
        "nav.synergy_layer",
        "r_syn",
        "η_cap",
        "manip.eef_evolution",
        "nav.motion_evidence",
        "τ_i",
    ] {
        assert!(out.contains(w), "plugins output lacks {w}");
    }
}

#[test]
fn bad_odometry_files_are_named_with_their_line() {
    let d = crate::tmp();
    let dir = d.path();
    let map = guider::demo::write_map(dir, "m", &guider::demo::warehouse()).unwrap();
    let map = map.to_str().unwrap();
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    let cases: [(&str, &str, &[&str]); 6] = [
        (
            "missing.csv",
            "t,x,y,vx\n0,0,0,0\n",
            &["missing.csv:1", "missing column `vy`", "t,x,y,vx,vy"],
        ),
        (
            "nan.csv",
            "t,x,y,vx,vy\n0,0,0,0,0\n0.05,NaN,0,0,0\n",
            &["nan.csv:3", "column `x`", "finite"],
        ),
        (
            "inf.csv",
            "t,x,y,vx,vy\n0,0,0,inf,0\n",
            &["inf.csv:2", "column `vx`"],
        ),
        (
            "back.csv",
            "t,x,y,vx,vy\n0.1,0,0,0,0\n0.05,0,0,0,0\n",
            &["back.csv:3", "time goes backwards"],
        ),
        ("empty.csv", "", &["empty.csv", "empty file"]),
        (
            "text.csv",
            "t,x,y,vx,vy\n0,zero,0,0,0\n",
            &["text.csv:2", "expected a number", "zero"],
        ),
    ];
    for (name, text, wants) in cases {
        let f = write(dir, name, text);
        let (code, _, err) = guider(&["nav", "--map", map, "--odom", &f, "--out", out]);
        assert_eq!(code, 2, "{name}: {err}");
        one_line_error(&err, wants);
    }
}

#[test]
fn bad_maps_and_objects_are_named() {
    let d = crate::tmp();
    let dir = d.path();
    let odom = write(dir, "odom.csv", "t,x,y,vx,vy\n0,0,0,0,0\n");
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    let yaml = write(dir, "nomap.yaml", "image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n");
    let (code, _, err) = guider(&["nav", "--map", &yaml, "--odom", &odom, "--out", out]);
    assert_eq!(code, 2);
    one_line_error(&err, &["nomap.yaml:1", "missing.pgm", "does not exist"]);
    let yaml = write(dir, "badres.yaml", "image: x.png\nresolution: -1\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n");
    let (code, _, err) = guider(&["nav", "--map", &yaml, "--odom", &odom, "--out", out]);
    assert_eq!(code, 2);
    one_line_error(&err, &["badres.yaml:2", "resolution"]);

    let tcp = write(dir, "tcp.csv", "t,x,y,z\n0,0,0,0\n0.004,0,0,0\n");
    let obj = write(dir, "o.json", "[\n {\"id\": \"a\", \"centroid\": [0, 0, 0], \"p0\": 0.5},\n {\"id\": \"b\", \"centroid\": [0, 0, 0], \"p0\": 1.5}\n]\n");
    let (code, _, err) = guider(&["eef", "--objects", &obj, "--tcp", &tcp, "--out", out]);
    assert_eq!(code, 2);
    one_line_error(&err, &["o.json:3", "p0 = 1.5 is outside [0, 1]"]);
    let obj = write(
        dir,
        "o2.json",
        "[{\"id\": \"a\", \"centroid\": [0, 0], \"p0\": 0.5}]",
    );
    let (code, _, err) = guider(&["eef", "--objects", &obj, "--tcp", &tcp, "--out", out]);
    assert_eq!(code, 2);
    one_line_error(&err, &["o2.json:1", "centroid"]);
}

#[test]
fn eef_runs_one_row_per_tick_in_input_order() {
    let d = crate::tmp();
    let dir = d.path();
    let obj = dir.join("objects.json");
    guider::demo::write_objects(&obj, &guider::demo::table_objects()).unwrap();
    let tcp = dir.join("tcp.csv");
    let samples = guider::demo::reach([0.25, 0.0, 0.35], [0.6, 0.0, 0.1], 1.0, 0.2);
    guider::demo::write_tcp(&tcp, &samples).unwrap();
    let out = dir.join("out");
    let (code, _, err) = guider(&[
        "eef",
        "--objects",
        obj.to_str().unwrap(),
        "--tcp",
        tcp.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(out.join("probs.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), "t,cube_blue_left,cube_yellow,marker");
    assert_eq!(lines.count(), samples.len(), "one row per 250 Hz sample");
    assert!(out.join("probs.png").is_file());
}

#[test]
fn bundled_examples_are_what_the_demo_writes() {
    let d = crate::tmp();
    guider::commands::demo(d.path()).unwrap();
    for f in [
        "warehouse.yaml",
        "warehouse.png",
        "odom.csv",
        "tcp.csv",
        "objects.json",
    ] {
        let ours = std::fs::read(crate::root().join("examples/data").join(f)).unwrap();
        let fresh = std::fs::read(d.path().join("inputs").join(f)).unwrap();
        assert!(ours == fresh, "examples/data/{f} is stale: regenerate with `guider demo --out DIR` and copy DIR/inputs");
    }
    // And the stage command runs on them as documented in the README (into a folder of its
    // own: the library call above wrote no run manifest, so `nav/` is no guider run's).
    let map = crate::root().join("examples/data/warehouse.yaml");
    let odom = crate::root().join("examples/data/odom.csv");
    let out = d.path().join("nav-run");
    let (code, stdout, err) = guider(&[
        "nav",
        "--map",
        map.to_str().unwrap(),
        "--odom",
        odom.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(stdout.contains("layer updates"), "{stdout}");
}

#[test]
fn absurd_timestamps_are_refused_not_run() {
    let d = crate::tmp();
    let dir = d.path();
    let map = guider::demo::write_map(dir, "m", &guider::demo::warehouse()).unwrap();
    let out = dir.join("out");
    let nav = |odom: &str| {
        guider(&[
            "nav",
            "--map",
            map.to_str().unwrap(),
            "--odom",
            odom,
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let f = write(
        dir,
        "huge.csv",
        "t,x,y,vx,vy\n-9.3e9,0,0,0,0\n9.3e9,1,0,0,0\n",
    );
    let (code, _, err) = nav(&f);
    assert_eq!(code, 2);
    one_line_error(&err, &["huge.csv:2", "out of range"]);
    // A gap of 10⁷ s inside one stream: refused at its line (it would be 2.5·10⁹ idle ticks).
    let f = write(dir, "long.csv", "t,x,y,vx,vy\n0,0,0,0,0\n1e7,1,0,0,0\n");
    let (code, _, err) = nav(&f);
    assert_eq!(code, 2);
    one_line_error(&err, &["long.csv:3", "time gap of 10000000 s", "3600 s"]);
    // No gap over an hour, but 1200 hours in all: 1.08·10⁹ ticks of 4 ms, over the 10⁹ cap.
    let rows: String = (0..1201)
        .map(|k| format!("{},0,0,0,0\n", k * 3600))
        .collect();
    let f = write(dir, "longer.csv", &format!("t,x,y,vx,vy\n{rows}"));
    let (code, _, err) = nav(&f);
    assert_eq!(code, 2);
    one_line_error(&err, &["longer.csv", "1080000001 ticks", "time column"]);
}

#[test]
fn object_ids_with_commas_are_quoted_in_probs_csv() {
    let d = crate::tmp();
    let dir = d.path();
    let obj = write(dir, "o.json", "[{\"id\": \"a,b\", \"centroid\": [0.5, 0, 0], \"p0\": 0.5}, {\"id\": \"c\", \"centroid\": [0.6, 0, 0], \"p0\": 0.5}]");
    let tcp = write(dir, "t.csv", "t,x,y,z\n0,0,0,0.3\n0.004,0,0,0.3\n");
    let out = dir.join("out");
    let (code, _, err) = guider(&[
        "eef",
        "--objects",
        &obj,
        "--tcp",
        &tcp,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let csv = std::fs::read_to_string(out.join("probs.csv")).unwrap();
    assert_eq!(csv.lines().next().unwrap(), "t,\"a,b\",c");
}
