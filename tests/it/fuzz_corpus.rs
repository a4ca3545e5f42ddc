//! The fuzz corpus as an ordinary test (issue 17, point 4): every seed of `fuzz/corpus/<target>/`
//! and every minimised crash of `fuzz/crashes/<target>/` goes through the fuzz target's own body
//! (`fuzz/src/targets.rs` and `fuzz/src/config_target.rs`, included here as they are), which must
//! return: `Ok` or `Err` from the reader, never a panic. So every crash the fuzzer found and that
//! was fixed stays fixed, without AFL. The campaigns themselves: docs/reliability.md, "Fuzzing".

use std::path::{Path, PathBuf};

#[path = "../../fuzz/src/config_target.rs"]
mod config_target;
#[path = "../../fuzz/src/targets.rs"]
mod targets;

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz")
}

/// Every target: the reader targets and the config target.
fn all_targets() -> Vec<(&'static str, targets::Body)> {
    let mut all = targets::TARGETS.to_vec();
    all.push(("config", config_target::config));
    all
}

/// Runs every file of `fuzz/corpus/<target>/` and `fuzz/crashes/<target>/` through `body` (in
/// name order, each path printed first so that a panic names its input); returns how many.
fn replay(target: &str, body: targets::Body) -> usize {
    let mut n = 0;
    for kind in ["corpus", "crashes"] {
        let Ok(entries) = std::fs::read_dir(fuzz_dir().join(kind).join(target)) else {
            continue;
        };
        let mut files: Vec<PathBuf> = entries
            .map(|e| e.expect("readable folder").path())
            .filter(|p| p.is_file())
            .collect();
        files.sort();
        for p in files {
            eprintln!("{}", p.display());
            body(&std::fs::read(&p).expect("readable corpus file"));
            n += 1;
        }
    }
    n
}

fn replay_target(target: &str) {
    let (_, body) = all_targets()
        .into_iter()
        .find(|(name, _)| *name == target)
        .expect("a fuzz target of this name");
    assert!(
        replay(target, body) > 0,
        "fuzz/corpus/{target}/ has no seed"
    );
    let _ = std::fs::remove_dir_all(targets::scratch(target));
}

#[test]
fn fuzz_corpus_map() {
    replay_target("map");
}

#[test]
fn fuzz_corpus_csv() {
    replay_target("csv");
}

#[test]
fn fuzz_corpus_camera_info() {
    replay_target("camera_info");
}

#[test]
fn fuzz_corpus_pose() {
    replay_target("pose");
}

#[test]
fn fuzz_corpus_depth_png() {
    replay_target("depth_png");
}

#[test]
fn fuzz_corpus_mcap() {
    replay_target("mcap");
}

#[test]
fn fuzz_corpus_rosbag2() {
    replay_target("rosbag2");
}

#[test]
fn fuzz_corpus_objects() {
    replay_target("objects");
}

#[test]
fn fuzz_corpus_rgb_png() {
    replay_target("rgb_png");
}

#[test]
fn fuzz_corpus_config() {
    replay_target("config");
    let _ = std::fs::remove_dir_all(config_target::config_dir());
}

/// Every folder of fuzz/corpus/ and fuzz/crashes/ is a target's, and every target has a test
/// above (so that no folder of inputs is silently left out).
#[test]
fn fuzz_corpus_folders_are_targets() {
    let names: Vec<&str> = all_targets().iter().map(|(n, _)| *n).collect();
    let tested = [
        "map",
        "csv",
        "camera_info",
        "pose",
        "depth_png",
        "mcap",
        "rosbag2",
        "objects",
        "rgb_png",
        "config",
    ];
    let mut sorted = names.clone();
    sorted.sort();
    let mut tested_sorted = tested.to_vec();
    tested_sorted.sort();
    assert_eq!(sorted, tested_sorted, "a fuzz target without its test here");
    for kind in ["corpus", "crashes"] {
        let Ok(entries) = std::fs::read_dir(fuzz_dir().join(kind)) else {
            continue;
        };
        for e in entries {
            let name = e.expect("readable folder").file_name();
            let name = name.to_string_lossy();
            assert!(
                names.contains(&name.as_ref()),
                "fuzz/{kind}/{name}: no fuzz target of that name (targets: {names:?})"
            );
        }
    }
}
