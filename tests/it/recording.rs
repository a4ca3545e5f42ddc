//! Issue 4, items 6-9: a simulated trial written as MCAP and read back gives the same samples;
//! the file parses with the Python reference reader; `guider simulate` is byte-deterministic;
//! a recording with other topic names replays through `[input.topics]`; bad recordings give
//! one-line errors.

use std::path::Path;
use std::process::Command;

use guider_bag::recording::{read_recording, InputSettings};
use guider_sim::{defaults, simulate_with, SimConfig, Trial};

/// A T5 trial (base redirection, then the coffee can and the fruit) of participant 2 at a
/// quarter of the image size, so that the debug test stays fast.
fn trial() -> Trial {
    let world = defaults::warehouse().unwrap();
    let task = defaults::task("T5").unwrap();
    let style = guider_sim::Style::participant(2, 0).unwrap();
    let cfg = SimConfig {
        image_downscale: 4,
        ..SimConfig::default()
    };
    simulate_with(&world, &task, &style, 2, 0, &cfg).unwrap()
}

fn write(trial: &Trial, dir: &Path) -> std::path::PathBuf {
    let p = dir.join("trial.mcap");
    guider::record::write_trial(trial, &p).unwrap();
    p
}

#[test]
fn a_trial_written_and_read_back_gives_the_same_samples() {
    let d = crate::tmp();
    let t = trial();
    let path = write(&t, d.path());
    let r = read_recording(&path, &InputSettings::default()).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);

    // Map: the same ternary grid.
    let map = r.map.as_ref().unwrap();
    assert_eq!(map.geometry, t.map.geometry);
    assert_eq!(map.occ, t.map.occ);

    // Odometry: every sample, map-frame velocity from the body-frame twist.
    assert_eq!(r.odom.len(), t.odom.len());
    for (a, b) in r.odom.iter().zip(&t.odom) {
        let c = b.to_core();
        assert_eq!(a.t_ns, c.t_ns);
        for (x, y) in [(a.x, c.x), (a.y, c.y), (a.vx, c.vx), (a.vy, c.vy)] {
            assert!((x - y).abs() < 1e-9, "{a:?} vs {c:?}");
        }
    }

    // TCP: recorded in base_link, moved into the map through the 20 Hz TF; the base stands still
    // while the arm moves, so the map positions come back exactly (to rounding).
    assert_eq!(r.tcp.len(), t.tcp.len());
    for (a, b) in r.tcp.iter().zip(&t.tcp) {
        assert_eq!(a.t_ns, b.t_ns);
        for k in 0..3 {
            assert!((a.p[k] - b.p_map[k]).abs() < 1e-6, "{a:?} vs {b:?}");
        }
    }

    // The manipulation phase starts at scan_end; the snapshot is the stored RGB-D frame.
    let scan_end = t.event("scan_end").unwrap().t_ns;
    assert_eq!(r.manip_start_ns, Some(scan_end));
    let s = r.snapshot.as_ref().unwrap();
    assert_eq!(s.t_ns, t.snapshot.t_ns);
    assert_eq!(s.depth, t.snapshot.depth);
    assert_eq!(Some(&s.rgb), t.snapshot.rgb.as_ref());
    assert_eq!(s.intrinsics, t.snapshot.intrinsics);
    let dp = s.pose.translation.vector - t.snapshot.camera_in_map.translation.vector;
    assert!(dp.norm() < 1e-9, "camera pose off by {dp:?}");
    assert!(s.pose.rotation.angle_to(&t.snapshot.camera_in_map.rotation) < 1e-9);

    // Events and ground truth.
    let names: Vec<&str> = r
        .events
        .iter()
        .map(|(_, v)| v["event"].as_str().unwrap())
        .collect();
    let want: Vec<&str> = t.events.iter().map(|e| e.name.as_str()).collect();
    assert_eq!(names, want);
    for ((tr, _), e) in r.events.iter().zip(&t.events) {
        assert_eq!(*tr, e.t_ns);
    }
    let intents: Vec<(i64, String, Option<String>)> = r
        .labels
        .iter()
        .filter(|(_, v)| v["kind"] == "intent")
        .map(|(t, v)| {
            (
                *t,
                v["region"].as_str().unwrap().to_string(),
                v["object"].as_str().map(str::to_string),
            )
        })
        .collect();
    let want: Vec<(i64, String, Option<String>)> = t
        .truth
        .iter()
        .map(|c| (c.t_ns, c.region.clone(), c.object.clone()))
        .collect();
    assert_eq!(intents, want);
    assert_eq!(r.cues.len(), t.events_named("cue").count());
    // Each cue's reaction reaches the events topic with its detail: the cue's time and the new
    // goal (T5: the coffee can at R2, then the fruit).
    let reactions: Vec<&serde_json::Value> = r
        .events
        .iter()
        .filter(|(_, v)| v["event"] == "reaction")
        .map(|(_, v)| &v["detail"])
        .collect();
    let cues: Vec<i64> = t.events_named("cue").map(|e| e.t_ns).collect();
    assert_eq!(reactions.len(), 2);
    for (d, (cue, object)) in reactions
        .iter()
        .zip(cues.iter().zip(["coffee_can", "fruit"]))
    {
        assert_eq!(d["cue_ns"].as_i64(), Some(*cue));
        assert_eq!(
            (d["region"].as_str(), d["object"].as_str()),
            (Some("R2"), Some(object))
        );
    }
}

#[test]
fn the_python_reference_reader_parses_a_simulated_trial() {
    let d = crate::tmp();
    let path = write(&trial(), d.path());
    let ok = crate::python()
        .args(["-c", "import mcap, mcap_ros2"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert_eq!(
            std::env::var("GUIDER_SKIP_PYTHON").as_deref(),
            Ok("1"),
            "python3 cannot import mcap, mcap_ros2: run `pip install mcap mcap-ros2-support` (or set GUIDER_SKIP_PYTHON=1)"
        );
        return;
    }
    let out = crate::python()
        .arg(crate::root().join("bag/tests/python/read_bag.py"))
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["profile"], "ros2");
    let bag = guider_bag::BagReader::open(&path).unwrap();
    let topics = v["topics"].as_object().unwrap();
    assert_eq!(topics.len(), bag.topics().len());
    for t in bag.topics() {
        let py = &topics[&t.topic];
        assert_eq!(py["type"], t.type_name.as_str(), "{}", t.topic);
        assert_eq!(py["count"].as_u64(), Some(t.count), "{}", t.topic);
    }
    // A decoded value: the first odometry's x as Python sees it.
    let first: Vec<(u64, guider_bag::msgs::nav_msgs::Odometry)> = bag.read_topic("/odom").unwrap();
    assert_eq!(
        topics["/odom"]["probe"]["pose_x"].as_f64(),
        Some(first[0].1.pose.pose.position.x)
    );
}

#[test]
fn simulate_is_byte_deterministic_and_inspect_summarises() {
    let bin = env!("CARGO_BIN_EXE_guider");
    let d = crate::tmp();
    let run = |dir: &Path, threads: &str| {
        let out = Command::new(bin)
            .env("RAYON_NUM_THREADS", threads)
            .args(["simulate", "--participants", "1", "--tasks", "T1", "--out"])
            .arg(dir)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read(dir.join("P1_T1.mcap")).unwrap()
    };
    let a = run(&d.path().join("a"), "1");
    let b = run(&d.path().join("b"), "2");
    assert!(a == b, "the same seed gave different bytes");
    assert!(d.path().join("a/map.yaml").is_file());
    let out = Command::new(bin)
        .arg("inspect")
        .arg(d.path().join("a/P1_T1.mcap"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    for want in [
        "/odom",
        "nav_msgs/msg/Odometry",
        "scan_end",
        "yellow_cube",
        "T1",
    ] {
        assert!(text.contains(want), "inspect output lacks {want}:\n{text}");
    }
    // A broken recording: one line, exit 2.
    let bad = d.path().join("bad.mcap");
    std::fs::write(&bad, &a[..a.len() / 2]).unwrap();
    let out = Command::new(bin).arg("inspect").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("bad.mcap"), "{err}");
}

/// `guider inspect` on bags written by other tools with a real robot's topic names (Foxglove's
/// `mcap_ros2` writer: one .mcap file; the `rosbags` writer: a rosbag2 folder): every topic with
/// its type, count and rate, whatever the names; with a config naming the topics, which input
/// each feeds and which are missing; a type guider cannot decode is listed, not refused.
#[test]
fn inspect_lists_any_bag_and_maps_its_topics_to_the_configs_inputs() {
    let ok = crate::python()
        .args(["-c", "import mcap_ros2, rosbags"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert_eq!(
            std::env::var("GUIDER_SKIP_PYTHON").as_deref(),
            Ok("1"),
            "python cannot import mcap_ros2, rosbags: run the README's test command (it makes .venv) or set GUIDER_SKIP_PYTHON=1"
        );
        return;
    }
    let bin = env!("CARGO_BIN_EXE_guider");
    let d = crate::tmp();
    let config = d.path().join("robot.toml");
    std::fs::write(
        &config,
        format!(
            "extends = {:?}\n[input.topics]\nodom = \"/odometry/filtered\"\n\
             color = \"/camera/camera/color/image_raw\"\n\
             color_info = \"/camera/camera/color/camera_info\"\n",
            crate::root().join("configs/guider.toml")
        ),
    )
    .unwrap();
    for (writer, name) in [("mcap_ros2", "robot.mcap"), ("rosbags", "robot_bag")] {
        let bag = d.path().join(name);
        let o = crate::python()
            .arg(crate::root().join("bag/tests/python/write_robot_bag.py"))
            .arg(writer)
            .arg(&bag)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{writer}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let written: Vec<(String, String, u64, u64, u64)> =
            serde_json::from_slice(&o.stdout).unwrap();
        let inspect = |extra: &[&std::ffi::OsStr]| {
            let o = Command::new(bin)
                .arg("inspect")
                .arg(&bag)
                .args(extra)
                .output()
                .unwrap();
            assert!(
                o.status.success(),
                "{writer}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            String::from_utf8(o.stdout).unwrap()
        };
        // Without a config: the listing, and the built-in names' inputs mostly missing.
        let text = inspect(&[]);
        let t0 = written.iter().map(|w| w.3).min().unwrap();
        for (topic, ty, count, first, last) in &written {
            let row = text
                .lines()
                .find(|l| l.split_whitespace().next() == Some(topic.as_str()))
                .unwrap_or_else(|| panic!("{writer}: no row for {topic}:\n{text}"));
            let cells: Vec<&str> = row.split_whitespace().collect();
            assert_eq!(cells[1], ty, "{writer}: {row}");
            assert_eq!(cells[2], count.to_string(), "{writer}: {row}");
            assert_eq!(
                cells[3],
                format!("{:.3}", (first - t0) as f64 * 1e-9),
                "{writer}: {row}"
            );
            assert_eq!(
                cells[4],
                format!("{:.3}", (last - t0) as f64 * 1e-9),
                "{writer}: {row}"
            );
            if *count >= 2 {
                let hz = (count - 1) as f64 / ((last - first) as f64 * 1e-9);
                assert_eq!(cells[5], format!("{hz:.2}"), "{writer}: {row}");
            }
        }
        assert!(text.contains("odom        /odom"), "{text}");
        assert!(
            text.contains("MISSING (required: nav_msgs/msg/Odometry)"),
            "{text}"
        );
        assert!(
            text.contains("replay needs the inputs marked MISSING"),
            "{text}"
        );
        // With the robot's names: odometry and colour found, TCP and depth still missing, the
        // compressed stream and the diagnostics not read.
        let text = inspect(&["--config".as_ref(), config.as_os_str()]);
        let line = |key: &str| {
            text.lines()
                .find(|l| l.split_whitespace().next() == Some(key))
                .unwrap_or_else(|| panic!("{writer}: no input line {key}:\n{text}"))
                .to_string()
        };
        assert!(
            line("odom").contains("/odometry/filtered") && line("odom").ends_with("10 messages")
        );
        assert!(line("color").ends_with("3 messages"), "{}", line("color"));
        assert!(line("map").ends_with("1 message"), "{}", line("map"));
        assert!(line("tcp").contains("MISSING (required for the manipulation phase"));
        assert!(line("depth").contains("MISSING"));
        assert!(line("labels").contains("absent (optional"));
        assert!(
            text.contains("not read: /camera/camera/color/image_raw/compressed (sensor_msgs/msg/CompressedImage), /diagnostics (diagnostic_msgs/msg/DiagnosticArray)"),
            "{text}"
        );
    }
}

#[test]
fn other_topic_names_replay_through_the_topic_map() {
    // Rewrite a trial under other names, as a user's robot would record it: the TCP as a TF frame
    // instead of a topic, depth as 32FC1 metres, colour as a PNG CompressedImage, no labels.
    use guider_bag::msgs::nav_msgs::Odometry;
    use guider_bag::msgs::tf2_msgs::TFMessage;
    let d = crate::tmp();
    let t = trial();
    let src = write(&t, d.path());
    let bag = guider_bag::BagReader::open(&src).unwrap();
    let renamed = d.path().join("robot.mcap");
    let mut w = guider_bag::BagWriter::create(&renamed).unwrap();
    let mut st: TFMessage = TFMessage {
        transforms: Vec::new(),
    };
    st.transforms
        .push(guider_bag::msgs::geometry_msgs::TransformStamped {
            header: guider_bag::msgs::std_msgs::Header {
                stamp: Default::default(),
                frame_id: "map".into(),
            },
            child_frame_id: "odom".into(),
            transform: guider_bag::msgs::geometry_msgs::Transform {
                translation: guider_bag::msgs::geometry_msgs::Vector3 {
                    x: 1.0,
                    y: 2.0,
                    z: 0.0,
                },
                rotation: guider_bag::msgs::geometry_msgs::Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                },
            },
        });
    w.write("/tf_static", 0, &st).unwrap();
    let mut all: Vec<_> = bag.all_messages().collect::<Result<Vec<_>, _>>().unwrap();
    all.sort_by_key(|m| m.log_time_ns);
    for m in &all {
        match m.topic.as_str() {
            "/odom" => {
                // In an `odom` frame offset by (1, 2) from the map (a static map → odom).
                let mut o: Odometry = m.decode_as().unwrap();
                o.header.frame_id = "odom".into();
                o.pose.pose.position.x -= 1.0;
                o.pose.pose.position.y -= 2.0;
                w.write("/robot/odom", m.log_time_ns, &o).unwrap();
            }
            "/tf" => {
                let tf: TFMessage = m.decode_as().unwrap();
                w.write("/robot/tf", m.log_time_ns, &tf).unwrap();
            }
            "/tcp_pose" => {
                // The TCP as a TF frame `tool0` under base_link.
                let p: guider_bag::msgs::geometry_msgs::PoseStamped = m.decode_as().unwrap();
                let tf = TFMessage {
                    transforms: vec![guider_bag::msgs::geometry_msgs::TransformStamped {
                        header: p.header.clone(),
                        child_frame_id: "tool0".into(),
                        transform: guider_bag::msgs::geometry_msgs::Transform {
                            translation: guider_bag::msgs::geometry_msgs::Vector3 {
                                x: p.pose.position.x,
                                y: p.pose.position.y,
                                z: p.pose.position.z,
                            },
                            rotation: p.pose.orientation,
                        },
                    }],
                };
                w.write("/robot/tf", m.log_time_ns, &tf).unwrap();
            }
            "/guider/labels" | "/guider/cues" => {}
            "/map" => {
                let g: guider_bag::msgs::nav_msgs::OccupancyGrid = m.decode_as().unwrap();
                w.write("/map", m.log_time_ns, &g).unwrap();
            }
            "/guider/events" => {
                let e: guider_bag::msgs::std_msgs::String = m.decode_as().unwrap();
                w.write("/guider/events", m.log_time_ns, &e).unwrap();
            }
            "/scan/points" => {
                let c: guider_bag::msgs::sensor_msgs::PointCloud2 = m.decode_as().unwrap();
                w.write("/scan/points", m.log_time_ns, &c).unwrap();
            }
            topic => {
                let i: Result<guider_bag::msgs::sensor_msgs::Image, _> = m.decode_as();
                let new = topic.replace("/camera/", "/cam/");
                match i {
                    // Depth as 32FC1 metres, colour as a PNG CompressedImage.
                    Ok(mut i) if i.encoding == "16UC1" => {
                        let mm: Vec<u16> = i
                            .data
                            .chunks(2)
                            .map(|c| u16::from_le_bytes([c[0], c[1]]))
                            .collect();
                        i.data = mm
                            .iter()
                            .flat_map(|&d| {
                                let m = if d == 0 { f32::NAN } else { d as f32 / 1000.0 };
                                m.to_le_bytes()
                            })
                            .collect();
                        i.encoding = "32FC1".into();
                        i.step = i.width * 4;
                        w.write(&new, m.log_time_ns, &i).unwrap()
                    }
                    Ok(i) => {
                        let img =
                            image::RgbImage::from_raw(i.width, i.height, i.data.clone()).unwrap();
                        let mut png = Vec::new();
                        img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
                            .unwrap();
                        let c = guider_bag::msgs::sensor_msgs::CompressedImage {
                            header: i.header.clone(),
                            format: "png".into(),
                            data: png,
                        };
                        w.write(
                            &new.replace("image_raw", "image_raw/compressed"),
                            m.log_time_ns,
                            &c,
                        )
                        .unwrap()
                    }
                    Err(_) => {
                        let c: guider_bag::msgs::sensor_msgs::CameraInfo = m.decode_as().unwrap();
                        w.write(&new, m.log_time_ns, &c).unwrap()
                    }
                }
            }
        }
    }
    w.finish().unwrap();
    let cfg_text = r#"
extends = "CONFIG"
[input]
manip_start = "scan_end"
tcp_frame = "tool0"
[input.topics]
odom = "/robot/odom"
tf = "/robot/tf"
color = "/cam/color/image_raw/compressed"
color_info = "/cam/color/camera_info"
depth = "/cam/aligned_depth_to_color/image_raw"
depth_info = "/cam/aligned_depth_to_color/camera_info"
"#
    .replace(
        "CONFIG",
        &crate::root()
            .join("configs/guider.toml")
            .display()
            .to_string(),
    );
    let cfg = d.path().join("robot.toml");
    std::fs::write(&cfg, cfg_text).unwrap();
    let plan = guider::commands::load_plan(Some(&cfg)).unwrap();
    let s = InputSettings::from_plan(&plan).unwrap();
    let r = read_recording(&renamed, &s).unwrap();
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
    // The odometry back in the map frame through map → odom.
    assert_eq!(r.odom.len(), t.odom.len());
    for (a, b) in r.odom.iter().zip(&t.odom) {
        let c = b.to_core();
        assert!(
            (a.x - c.x).abs() < 1e-9 && (a.y - c.y).abs() < 1e-9,
            "{a:?} vs {c:?}"
        );
        assert!((a.vx - c.vx).abs() < 1e-9 && (a.vy - c.vy).abs() < 1e-9);
    }
    // The TCP from TF (base_link → tool0, moved into the map at each stamp).
    assert_eq!(r.tcp.len(), t.tcp.len());
    for (a, b) in r.tcp.iter().zip(&t.tcp) {
        assert!(
            (0..3).all(|k| (a.p[k] - b.p_map[k]).abs() < 1e-6),
            "{a:?} vs {b:?}"
        );
    }
    assert!(r.labels.is_empty(), "a bag without labels");
    let snap = r.snapshot.expect("snapshot through the renamed topics");
    // 32FC1 metres back to millimetres, the PNG back to the same pixels.
    assert_eq!(snap.depth, t.snapshot.depth);
    assert_eq!(Some(&snap.rgb), t.snapshot.rgb.as_ref());

    // The same bag with the default names: the missing topics are named.
    let err = read_recording(&renamed, &InputSettings::default())
        .unwrap_err()
        .to_string();
    assert!(err.contains("robot.mcap"), "{err}");
    assert!(
        err.contains("/map") || (err.contains("/odom") && err.contains("missing")),
        "{err}"
    );

    // A bad [input] key is a config error with file and line.
    std::fs::write(
        &cfg,
        format!(
            "extends = {:?}\n[input]\nmanip_start = \"later\"\n",
            crate::root()
                .join("configs/guider.toml")
                .display()
                .to_string()
        ),
    )
    .unwrap();
    let plan = guider::commands::load_plan(Some(&cfg)).unwrap();
    let e = InputSettings::from_plan(&plan).unwrap_err().to_string();
    assert!(
        e.contains("robot.toml:3") && e.contains("manip_start"),
        "{e}"
    );
    std::fs::write(&cfg, "[input.topics]\nodometry = \"/x\"\n").unwrap();
    let plan = guider::commands::load_plan(Some(&cfg)).unwrap();
    let e = InputSettings::from_plan(&plan).unwrap_err().to_string();
    assert!(e.contains("odometry"), "{e}");
}

#[test]
fn replay_writes_the_timeline_and_scores_both_phases_the_same_way_twice() {
    // A full-resolution T1 trial (participant 5, the fastest), replayed twice.
    let d = crate::tmp();
    let world = defaults::warehouse().unwrap();
    let task = defaults::task("T1").unwrap();
    let style = guider_sim::Style::participant(5, 0).unwrap();
    let t = guider_sim::simulate(&world, &task, &style, 5, 0).unwrap();
    let path = write(&t, d.path());
    let bin = env!("CARGO_BIN_EXE_guider");
    let run = |out: &Path| {
        let o = Command::new(bin)
            .arg("replay")
            .arg(&path)
            .arg("--out")
            .arg(out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (
            std::fs::read(out.join("timeline.csv")).unwrap(),
            std::fs::read_to_string(out.join("metrics.json")).unwrap(),
        )
    };
    let (a, ma) = run(&d.path().join("a"));
    let (b, mb) = run(&d.path().join("b"));
    assert!(a == b && ma == mb, "replay is not deterministic");
    let text = String::from_utf8(a).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header
            .starts_with("t,nav_x,nav_y,nav_value,nav_region,truth_region,object,truth_object,p_"),
        "{header}"
    );
    assert!(
        header.contains("p_yellow_cube"),
        "the target was not perceived and named: {header}"
    );
    // One row per 4 ms tick from the first sample (t = 0) up to and including the first tick at
    // or after the last one.
    let rows = text.lines().count() - 1;
    let last = t.odom.last().unwrap().t_ns.max(t.tcp.last().unwrap().t_ns);
    let expect = ((last + 3_999_999) / 4_000_000 + 1) as usize;
    assert_eq!(rows, expect);
    let m: serde_json::Value = serde_json::from_str(&ma).unwrap();
    // T1 is a direct grasp: at contact the Synergy Map names R3, at the grasp command the EEF
    // layer names the yellow cube.
    for phase in ["navigation", "manipulation"] {
        let p = &m["methods"]["guider"][phase];
        assert_eq!(p["correct_at_end"], true, "{phase}: {p}");
        assert!(p["rtcp_s"].as_f64().unwrap() > 0.0, "{phase}: {p}");
        let s = p["stability_pct"].as_f64().unwrap();
        assert!((0.0..=100.0).contains(&s), "{phase}: {p}");
    }
    assert_eq!(m["area_at_snapshot"]["region"], "R3");
    // The baselines are scored on their own phase, the same way.
    for (method, phase) in [
        ("boir", "navigation"),
        ("forecast", "manipulation"),
        ("goal_prediction", "manipulation"),
    ] {
        let p = &m["methods"][method][phase];
        let s = p["stability_pct"].as_f64().unwrap();
        assert!((0.0..=100.0).contains(&s), "{method}: {p}");
    }
    assert!(d.path().join("a/baselines.csv").is_file());
    for f in [
        "belief_start.png",
        "belief_handover.png",
        "belief_end.png",
        "probabilities.png",
    ] {
        assert!(d.path().join("a").join(f).is_file(), "{f}");
    }
}

/// A trial re-written message by message by Foxglove's `mcap_ros2` writer (its own chunking,
/// zstd, schema and index records; `bag/tests/python/rewrite_bag.py`) replays to the same
/// timeline, metrics and baselines, byte for byte, as the file guider wrote; and the same copy
/// with two odometry header stamps exchanged (stamps running backwards in log order once, which
/// guider's own writer cannot produce) replays with a warning that says so.
#[test]
fn a_trial_rewritten_by_mcap_ros2_replays_to_the_same_bytes() {
    if !crate::python_ready("mcap, mcap_ros2") {
        return;
    }
    // Each copy is `trial.mcap` in its own folder and is replayed from there, so that the
    // path metrics.json records is the same.
    let d = crate::tmp();
    std::fs::create_dir_all(d.path().join("ours")).unwrap();
    let ours = write(&trial(), &d.path().join("ours"));
    let rewrite = |name: &str, extra: &[&str]| {
        std::fs::create_dir_all(d.path().join(name)).unwrap();
        let out = d.path().join(name).join("trial.mcap");
        let o = crate::python()
            .arg(crate::root().join("bag/tests/python/rewrite_bag.py"))
            .arg(&ours)
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let theirs = rewrite("theirs", &[]);
    let swapped = rewrite("swapped", &["--swap-odom-stamps", "/odom"]);
    assert_ne!(
        std::fs::read(&ours).unwrap(),
        std::fs::read(&theirs).unwrap(),
        "the copy should be laid out by mcap_ros2, not be guider's bytes"
    );
    let bin = env!("CARGO_BIN_EXE_guider");
    let replay = |bag: &Path, out: &str| {
        let out = d.path().join(out);
        let o = Command::new(bin)
            .current_dir(bag.parent().unwrap())
            .arg("--quiet")
            .arg("replay")
            .arg("trial.mcap")
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let files: Vec<Vec<u8>> = ["timeline.csv", "metrics.json", "baselines.csv"]
            .iter()
            .map(|f| std::fs::read(out.join(f)).unwrap())
            .collect();
        (files, String::from_utf8(o.stderr).unwrap())
    };
    let (a, a_err) = replay(&ours, "ours-out");
    let (b, b_err) = replay(&theirs, "theirs-out");
    assert!(a == b, "the mcap_ros2 copy replays to other bytes");
    assert!(
        !a_err.contains("backwards") && !b_err.contains("earlier than"),
        "{b_err}"
    );
    let (_, s_err) = replay(&swapped, "swapped-out");
    assert!(
        s_err.contains("warning: ")
            && s_err.contains(
                "topic /odom: 1 header stamp(s) earlier than the message before (in log order)"
            ),
        "{s_err}"
    );
}
