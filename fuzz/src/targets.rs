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
use guider_bag::msgs::nav_msgs::Odometry;
use guider_bag::msgs::std_msgs::Header;
use guider_bag::recording::{read_recording, InputSettings};
use guider_bag::{BagWriter, Compression, WriterOptions};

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
    ("rosbag2", rosbag2),
    ("objects", objects),
    ("rgb_png", rgb_png),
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

/// `guider perceive --rgb RGB.png`: [`vision::load_rgb_png`].
pub fn rgb_png(data: &[u8]) {
    let path = scratch("rgb_png").join("rgb.png");
    put(&path, data);
    let _ = vision::load_rgb_png(&path);
}

/// `guider eef --objects OBJECTS.json`: [`text::load_objects`].
pub fn objects(data: &[u8]) {
    let path = scratch("objects").join("objects.json");
    put(&path, data);
    let _ = text::load_objects(&path);
}

/// `guider inspect FILE.mcap` and `guider replay`: [`inspect_and_replay`] on the input as an MCAP
/// file.
pub fn mcap(data: &[u8]) {
    let path = scratch("mcap").join("trial.mcap");
    put(&path, data);
    inspect_and_replay(&path);
}

/// The MCAP files beside the fuzzed `metadata.yaml`: `bag/b_0.mcap` and `bag/b_1.mcap`, two
/// `/odom` messages each (uncompressed chunks, so that the reading stays fast).
const ROSBAG2_FILES: &[(&str, [u64; 2])] = &[
    ("b_0.mcap", [1_000_000_000, 1_100_000_000]),
    ("b_1.mcap", [1_200_000_000, 1_300_000_000]),
];

/// Writes `path` with guider's own [`BagWriter`]: an `/odom` message at each of `times` (ns).
fn write_odom_bag(path: &Path, times: [u64; 2]) {
    let options = WriterOptions {
        compression: Compression::None,
        ..WriterOptions::default()
    };
    let mut w = BagWriter::create_with(path, options).expect("cannot start a fuzz MCAP");
    for t in times {
        let msg = Odometry {
            header: Header {
                frame_id: "odom".into(),
                ..Header::default()
            },
            child_frame_id: "base_link".into(),
            ..Odometry::default()
        };
        w.write("/odom", t, &msg)
            .expect("cannot write a fuzz MCAP message");
    }
    w.finish().expect("cannot finish a fuzz MCAP");
}

/// `guider inspect BAG/` and `guider replay` on a rosbag2 folder: the input is the folder's
/// `metadata.yaml`; the folder (`bag/` in this target's scratch folder) also holds the MCAP files
/// of [`ROSBAG2_FILES`] (written when missing), so that the paths it lists can resolve, directly
/// or, as old rosbag2 versions wrote them, from the folder's parent (`bag/b_0.mcap`). Then
/// [`inspect_and_replay`] on the folder.
pub fn rosbag2(data: &[u8]) {
    let dir = scratch("rosbag2").join("bag");
    std::fs::create_dir_all(&dir).expect("cannot create the fuzz bag folder");
    for (name, times) in ROSBAG2_FILES {
        let path = dir.join(name);
        if !path.is_file() {
            write_odom_bag(&path, *times);
        }
    }
    put(&dir.join("metadata.yaml"), data);
    inspect_and_replay(&dir);
}

/// What `guider inspect` and `guider replay` read from a bag (a file or a rosbag2 folder):
/// [`guider_bag::summary`] (its text, and the inputs it feeds, as `inspect` prints them), then
/// [`read_recording`] with the default `[input]` settings, both through `BagReader::open`.
fn inspect_and_replay(path: &Path) {
    let settings = InputSettings::default();
    if let Ok(summary) = guider_bag::summary(path) {
        let _ = summary.to_string();
        let inputs = guider_bag::input_topics::input_topics(&summary.topics, &settings);
        let _ = guider_bag::input_topics::describe(&summary.topics, &inputs);
    }
    let _ = read_recording(path, &settings);
}
