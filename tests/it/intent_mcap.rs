//! Issue 16, item 5: `guider replay TRIAL --out DIR --mcap` also writes `DIR/intent.mcap`, read
//! here with the Python `mcap` reader and `mcap-ros2-support` decoder
//! (tests/python/read_intent_mcap.py): every topic's ros2msg schema and type, its message count,
//! every log time a tick of `timeline.csv` (the recording's clock), and the values against the
//! timeline; `--mcap` changes no other output; `--mcap-max-cells` down-samples the Synergy Map.
//! Fails when the Python packages are missing unless GUIDER_SKIP_PYTHON=1.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

use serde_json::Value;

/// Runs `guider replay TRIAL --out OUT EXTRA...`; returns its stdout.
fn replay(trial: &Path, out: &Path, extra: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_guider"))
        .arg("replay")
        .arg(trial)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

/// The reader script's JSON for `DIR/intent.mcap`.
fn read_intent(dir: &Path, trial: &Path) -> Value {
    let script = crate::root().join("tests/python/read_intent_mcap.py");
    let o = crate::python()
        .arg(script)
        .arg(dir.join("intent.mcap"))
        .arg(trial)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "read_intent_mcap.py failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

/// `timeline.csv` as (header, rows of fields).
fn timeline(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(dir.join("timeline.csv")).unwrap();
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn u(v: &Value) -> u64 {
    v.as_u64().unwrap_or_else(|| panic!("not a u64: {v}"))
}

/// `t` of `timeline.csv` for a log time, computed as `replay` does.
fn t_field(log_ns: u64, start_ns: u64) -> String {
    ((log_ns as i64 - start_ns as i64) as f64 * 1e-9).to_string()
}

#[test]
fn replay_mcap_writes_the_intent_topics_time_aligned_with_the_timeline() {
    if !crate::python_ready("mcap.reader, mcap_ros2.decoder") {
        return;
    }
    // A short T1 trial (participant 5, the fastest; images downscaled 4×).
    let d = crate::tmp();
    let world = guider_sim::defaults::warehouse().unwrap();
    let task = guider_sim::defaults::task("T1").unwrap();
    let cfg = guider_sim::SimConfig {
        image_downscale: 4,
        ..Default::default()
    };
    let style = guider_sim::Style::participant(5, 0).unwrap();
    let t = guider_sim::simulate_with(&world, &task, &style, 5, 0, &cfg).unwrap();
    let trial = d.path().join("P5_T1.mcap");
    guider::record::write_trial(&t, &trial).unwrap();
    let (plain, full, pooled) = (
        d.path().join("plain"),
        d.path().join("full"),
        d.path().join("pooled"),
    );
    // The three replays at once (each runs on one thread).
    let said = std::thread::scope(|s| {
        let runs = [
            (&plain, vec![]),
            (&full, vec!["--mcap"]),
            (&pooled, vec!["--mcap", "--mcap-max-cells", "5000"]),
        ]
        .map(|(out, extra)| {
            let trial = &trial;
            s.spawn(move || replay(trial, out, &extra))
        });
        runs.map(|r| r.join().unwrap())
    });
    assert_eq!(said[1], said[0].replace("plain", "full"));

    // --mcap adds intent.mcap and changes no other output, byte for byte.
    let listing = |dir: &Path| -> BTreeMap<String, Vec<u8>> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                (
                    e.file_name().to_string_lossy().into_owned(),
                    std::fs::read(e.path()).unwrap(),
                )
            })
            .collect()
    };
    let (mut a, mut b) = (listing(&plain), listing(&full));
    assert!(b.remove("intent.mcap").is_some(), "no intent.mcap");
    // The run manifests differ by design: each names its own command line and files.
    assert!(a.remove("guider-run.json").is_some() && b.remove("guider-run.json").is_some());
    assert!(!a.contains_key("intent.mcap"));
    assert_eq!(
        a.keys().collect::<Vec<_>>(),
        b.keys().collect::<Vec<_>>(),
        "other files"
    );
    for (name, bytes) in &a {
        assert!(*bytes == b[name], "{name} differs with --mcap");
    }

    let (header, rows) = timeline(&full);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let objects: Vec<String> = header
        .iter()
        .filter_map(|h| h.strip_prefix("p_").map(str::to_string))
        .collect();
    assert!(!objects.is_empty(), "no object perceived: {header:?}");
    let got = read_intent(&full, &trial);
    let start = u(&got["start_ns"]);
    assert_eq!(got["profile"], "ros2");

    // Schemas, encodings and counts.
    let topics = got["topics"].as_object().unwrap();
    let with_p = rows
        .iter()
        .filter(|r| !r[col(&format!("p_{}", objects[0]))].is_empty())
        .count();
    let grids = got["grids"].as_array().unwrap();
    let expected = [
        (
            "/guider/intent/synergy_map",
            "nav_msgs/msg/OccupancyGrid",
            grids.len(),
        ),
        (
            "/guider/intent/area_peak",
            "geometry_msgs/msg/PointStamped",
            got["peaks"].as_array().unwrap().len(),
        ),
        (
            "/guider/intent/area_peak_marker",
            "visualization_msgs/msg/Marker",
            got["peaks"].as_array().unwrap().len(),
        ),
        (
            "/guider/intent/objects",
            "visualization_msgs/msg/MarkerArray",
            with_p,
        ),
        ("/guider/intent/region", "std_msgs/msg/String", rows.len()),
        ("/guider/intent/object", "std_msgs/msg/String", rows.len()),
        (
            "/guider/intent/truth_region",
            "std_msgs/msg/String",
            rows.len(),
        ),
        (
            "/guider/intent/truth_object",
            "std_msgs/msg/String",
            rows.len(),
        ),
    ];
    assert_eq!(topics.len(), expected.len(), "{topics:?}");
    for (topic, type_name, count) in expected {
        let t = &topics[topic];
        assert_eq!(t["type"], type_name, "{topic}");
        assert_eq!(t["schema_encoding"], "ros2msg", "{topic}");
        assert_eq!(t["encoding"], "cdr", "{topic}");
        assert_eq!(u(&t["count"]) as usize, count, "{topic}");
    }
    assert!(
        with_p > 0 && with_p < rows.len(),
        "{with_p} of {} rows",
        rows.len()
    );

    // The strings: one per tick, at the tick's time, the timeline's values.
    let strings = &got["strings"];
    let mut row_at: BTreeMap<u64, usize> = BTreeMap::new();
    for (topic, column) in [
        ("/guider/intent/region", "nav_region"),
        ("/guider/intent/object", "object"),
        ("/guider/intent/truth_region", "truth_region"),
        ("/guider/intent/truth_object", "truth_object"),
    ] {
        let msgs = strings[topic].as_array().unwrap();
        assert_eq!(msgs.len(), rows.len(), "{topic}");
        for (i, (m, row)) in msgs.iter().zip(&rows).enumerate() {
            let t = u(&m[0]);
            assert_eq!(t_field(t, start), row[0], "{topic} message {i}: time");
            assert_eq!(m[1], row[col(column)].as_str(), "{topic} at t = {}", row[0]);
            row_at.insert(t, i);
        }
    }
    assert_eq!(row_at.len(), rows.len(), "two ticks at one time");
    let named = |topic: &str| {
        strings[topic]
            .as_array()
            .unwrap()
            .iter()
            .filter(|m| m[1] != "")
            .count()
    };
    assert!(named("/guider/intent/region") > 0 && named("/guider/intent/object") > 0);

    // The peak: at each area update, the timeline's peak exactly; the timeline's peak changes
    // only at those ticks.
    let peaks = got["peaks"].as_array().unwrap();
    let mut peak_rows = Vec::new();
    for p in peaks {
        let t = u(&p["t"]);
        assert_eq!(u(&p["stamp"]), t);
        assert_eq!(p["frame"], "map");
        let i = row_at[&t];
        let row = &rows[i];
        let f = |s: &Value| s.as_str().unwrap().parse::<f64>().unwrap();
        assert_eq!(
            f(&p["x"]),
            row[col("nav_x")].parse::<f64>().unwrap(),
            "x at {}",
            row[0]
        );
        assert_eq!(
            f(&p["y"]),
            row[col("nav_y")].parse::<f64>().unwrap(),
            "y at {}",
            row[0]
        );
        assert_eq!(p["z"], 0.0);
        peak_rows.push(i);
    }
    // The peak's disc: the same times and position.
    let discs = got["peak_markers"].as_array().unwrap();
    assert_eq!(discs.len(), peaks.len());
    for (m, p) in discs.iter().zip(peaks) {
        assert_eq!(
            (&m["t"], &m["stamp"], &m["x"], &m["y"]),
            (&p["t"], &p["t"], &p["x"], &p["y"])
        );
        assert_eq!(
            (&m["frame"], &m["type"]),
            (&serde_json::json!("map"), &serde_json::json!(3))
        );
    }
    let nav = |r: &Vec<String>| {
        (
            r[col("nav_x")].clone(),
            r[col("nav_y")].clone(),
            r[col("nav_value")].clone(),
        )
    };
    let changes: Vec<usize> = (0..rows.len())
        .filter(|&i| {
            !rows[i][col("nav_x")].is_empty() && (i == 0 || nav(&rows[i]) != nav(&rows[i - 1]))
        })
        .collect();
    assert!(changes.len() > 2, "the peak never moved");
    for i in &changes {
        assert!(
            peak_rows.contains(i),
            "the peak changed at t = {} without a message",
            rows[*i][0]
        );
    }

    // The grids: at the first tick and at every area update, at the map's resolution, the
    // peak's cell round(100 · peak value).
    let bag = guider_bag::BagReader::open(&trial).unwrap();
    let map = bag
        .read_topic::<guider_bag::msgs::nav_msgs::OccupancyGrid>("/map")
        .unwrap()[0]
        .1
        .info;
    let (w, h) = (u64::from(map.width), u64::from(map.height));
    assert!(w * h > 100_000, "a small map: {w} × {h}");
    assert_eq!(row_at[&u(&grids[0]["t"])], 0, "no grid at the first tick");
    let peak_times: Vec<u64> = peaks.iter().map(|p| u(&p["t"])).collect();
    let mut checked = 0;
    for g in grids {
        let t = u(&g["t"]);
        assert_eq!(u(&g["stamp"]), t);
        assert_eq!(g["frame"], "map");
        assert_eq!(
            (u(&g["width"]), u(&g["height"]), u(&g["cells"])),
            (w, h, w * h)
        );
        assert_eq!(g["resolution"], f64::from(map.resolution));
        assert_eq!(
            g["origin"],
            serde_json::json!([map.origin.position.x, map.origin.position.y])
        );
        assert!(
            g["min"].as_i64().unwrap() >= 0 && g["max"].as_i64().unwrap() <= 100,
            "{g}"
        );
        let row = &rows[row_at[&t]];
        if !row[col("nav_value")].is_empty() {
            assert!(
                peak_times.contains(&t),
                "a grid at t = {} without its peak",
                row[0]
            );
            let v: f32 = row[col("nav_value")].parse().unwrap();
            assert_eq!(
                g["at_peak"].as_i64().unwrap(),
                (100.0 * v).round() as i64,
                "at t = {}",
                row[0]
            );
            checked += 1;
        }
    }
    assert_eq!(checked, peaks.len());
    assert!(grids.iter().any(|g| g["max"].as_i64().unwrap() > 0));

    // The object markers: a sphere and a label per object, each label's probability the
    // timeline's to the three decimals it shows.
    let markers = got["objects"].as_array().unwrap();
    for m in markers {
        let t = u(&m["t"]);
        assert_eq!(u(&m["stamp"]), t);
        assert_eq!(m["frames"], serde_json::json!(["map"]));
        assert_eq!(u(&m["spheres"]) as usize, objects.len());
        let row = &rows[row_at[&t]];
        let labels = m["labels"].as_object().unwrap();
        assert_eq!(labels.len(), objects.len());
        for o in &objects {
            let p: f64 = row[col(&format!("p_{o}"))].parse().unwrap();
            let shown = labels[o.as_str()].as_f64().unwrap();
            assert!(
                (shown - p).abs() <= 5e-4 + 1e-12,
                "{o} at t = {}: {shown} vs {p}",
                row[0]
            );
        }
    }

    // Down-sampled: the smallest factor k with at most 5000 cells, each cell its block's maximum
    // (so the peak's cell at least the peak's value).
    let (_, pooled_rows) = timeline(&pooled);
    assert_eq!(pooled_rows, rows);
    let k = (1..)
        .find(|k| w.div_ceil(*k) * h.div_ceil(*k) <= 5000)
        .unwrap();
    assert!(k > 1);
    let (pw, ph) = (w.div_ceil(k), h.div_ceil(k));
    let got = read_intent(&pooled, &trial);
    let grids = got["grids"].as_array().unwrap();
    assert!(!grids.is_empty());
    for g in grids {
        assert_eq!(
            (u(&g["width"]), u(&g["height"]), u(&g["cells"])),
            (pw, ph, pw * ph)
        );
        assert_eq!(
            g["resolution"],
            f64::from((f64::from(map.resolution) * k as f64) as f32)
        );
        let t = u(&g["t"]);
        let row = &rows[row_at[&t]];
        if let Ok(v) = row[col("nav_value")].parse::<f32>() {
            assert!(g["at_peak"].as_i64().unwrap() >= (100.0 * v).round() as i64);
        }
    }

    // docs/foxglove-layout.json reads only topics that exist: intent.mcap's and the recording's
    // (every string or key that starts with `/`, up to its message path; the 3D panel's
    // `publish` settings name topics Foxglove would publish, not read).
    fn add(s: &str, out: &mut BTreeSet<String>) {
        if s.starts_with('/') {
            out.insert(s.split(['.', '{']).next().unwrap().to_string());
        }
    }
    fn topics_in(v: &Value, out: &mut BTreeSet<String>) {
        match v {
            Value::String(s) => add(s, out),
            Value::Array(a) => a.iter().for_each(|x| topics_in(x, out)),
            Value::Object(o) => {
                for (k, x) in o {
                    if k != "publish" {
                        add(k, out);
                        topics_in(x, out);
                    }
                }
            }
            _ => {}
        }
    }
    let layout: Value = serde_json::from_str(
        &std::fs::read_to_string(crate::root().join("docs/foxglove-layout.json")).unwrap(),
    )
    .unwrap();
    let mut read = BTreeSet::new();
    topics_in(&layout, &mut read);
    let present: BTreeSet<String> = bag
        .topics()
        .iter()
        .map(|t| t.topic.clone())
        .chain(topics.keys().cloned())
        .collect();
    assert!(read.len() >= 8, "{read:?}");
    for t in &read {
        assert!(
            present.contains(t),
            "the layout reads {t}, which neither file has"
        );
    }

    // The option needs --mcap.
    let o = Command::new(env!("CARGO_BIN_EXE_guider"))
        .args(["replay", "x.mcap", "--out", "o", "--mcap-max-cells", "10"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("--mcap"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
