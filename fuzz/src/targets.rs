//! The fuzz targets' bodies: each writes the fuzzer's bytes where the command line reads a file
//! of that kind and calls the reader the command itself calls. A reader may return `Ok` or `Err`;
//! a panic, an abort, a hang or a blow-up is a finding. There is no `catch_unwind` here: the fuzz
//! binaries (`fuzz/src/bin/`) run these functions under AFL++, and guider's test suite replays
//! every file of `fuzz/corpus/<target>/` and `fuzz/crashes/<target>/` through them
//! (`tests/it/fuzz_corpus.rs`, which includes this file), so every fixed crash stays fixed.
//!
//! The config target (it needs the whole command line) is in `config_target.rs`.

use std::path::{Path, PathBuf};

use guider_bag::formats::{text, vision};
use guider_bag::recording::{read_recording, InputSettings};

/// A target's body: one input in, nothing out (a reader's `Err` is a normal outcome).
pub type Body = fn(&[u8]);

/// Every reader target: (name, body). The name is the binary's and the corpus folder's.
pub const TARGETS: &[(&str, Body)] = &[
    ("map", map),
    ("csv", csv),
    ("camera_info", camera_info),
    ("pose", pose),
    ("depth_png", depth_png),
    ("mcap", mcap),
];

/// A folder of this process for `target`'s files (created when missing). One process runs one
/// target at a time, so its files never mix with another target's.
pub fn scratch(target: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("guider-fuzz-{}-{target}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("cannot create the fuzz scratch folder");
    dir
}

/// Writes `data` to `path`; a write failure is the harness's, not the reader's.
pub fn put(path: &Path, data: &[u8]) {
    std::fs::write(path, data).expect("cannot write the fuzz input");
}

/// `guider nav --map MAP.yaml`: [`text::load_map`]. The input is the YAML, a NUL byte, then the
/// image, written beside `map.yaml` as both `map.pgm` and `map.png` (the reader picks the decoder
/// by the extension the YAML's `image` names); without a NUL byte there is no image file.
pub fn map(data: &[u8]) {
    let dir = scratch("map");
    let (yaml, image) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], Some(&data[i + 1..])),
        None => (data, None),
    };
    let yaml_path = dir.join("map.yaml");
    put(&yaml_path, yaml);
    for name in ["map.pgm", "map.png"] {
        let image_path = dir.join(name);
        match image {
            Some(bytes) => put(&image_path, bytes),
            None => {
                let _ = std::fs::remove_file(&image_path);
            }
        }
    }
    let _ = text::load_map(&yaml_path);
}

/// `guider nav --odom ODOM.csv` and `guider eef --tcp TCP.csv`: [`text::load_odom`] and
/// [`text::load_tcp`] on the same file (one CSV reader behind both).
pub fn csv(data: &[u8]) {
    let path = scratch("csv").join("input.csv");
    put(&path, data);
    let _ = text::load_odom(&path);
    let _ = text::load_tcp(&path);
}

/// `guider scan` / `guider perceive --camera CAMERA.yaml`: [`vision::load_camera_info`].
pub fn camera_info(data: &[u8]) {
    let path = scratch("camera_info").join("camera.yaml");
    put(&path, data);
    let _ = vision::load_camera_info(&path);
}

/// `guider scan` / `guider perceive --pose POSE.json`: [`vision::load_pose_json`].
pub fn pose(data: &[u8]) {
    let path = scratch("pose").join("pose.json");
    put(&path, data);
    let _ = vision::load_pose_json(&path);
}

/// `guider scan` / `guider perceive --depth DEPTH.png`: [`vision::load_depth_png`].
pub fn depth_png(data: &[u8]) {
    let path = scratch("depth_png").join("depth.png");
    put(&path, data);
    let _ = vision::load_depth_png(&path);
}

/// `guider inspect FILE.mcap` and `guider replay`: [`guider_bag::summary`] (its text, and the
/// inputs it feeds, as `inspect` prints them), then [`read_recording`] with the default `[input]`
/// settings, both through `BagReader::open`.
pub fn mcap(data: &[u8]) {
    let path = scratch("mcap").join("trial.mcap");
    put(&path, data);
    let settings = InputSettings::default();
    if let Ok(summary) = guider_bag::summary(&path) {
        let _ = summary.to_string();
        let inputs = guider_bag::input_topics::input_topics(&summary.topics, &settings);
        let _ = guider_bag::input_topics::describe(&summary.topics, &inputs);
    }
    let _ = read_recording(&path, &settings);
}
