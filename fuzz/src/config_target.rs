//! The config target's body: `guider check FUZZ.toml`, through the command line's own
//! [`guider::commands::load_plan`] (its plugin registry, the `[metrics]` check). The fuzzed file
//! sits beside a copy of `configs/guider.toml` and its tool files, so that `extends =
//! "guider.toml"` (and `tool = "tools/..."`) resolve. Included by `tests/it/fuzz_corpus.rs` too.

use std::path::PathBuf;
use std::sync::OnceLock;

/// The files the fuzzed config can extend or name, as in `configs/`.
const BASE_FILES: &[(&str, &str)] = &[
    ("guider.toml", include_str!("../../configs/guider.toml")),
    (
        "tools/robotiq_2f85.toml",
        include_str!("../../configs/tools/robotiq_2f85.toml"),
    ),
    (
        "tools/robotiq_2f140.toml",
        include_str!("../../configs/tools/robotiq_2f140.toml"),
    ),
    (
        "tools/suction_cup_30mm.toml",
        include_str!("../../configs/tools/suction_cup_30mm.toml"),
    ),
];

/// This process's config folder, with the base files written once.
pub fn config_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("guider-fuzz-{}-config", std::process::id()));
        for (name, text) in BASE_FILES {
            let p = dir.join(name);
            std::fs::create_dir_all(p.parent().expect("has a folder"))
                .expect("cannot create the fuzz config folder");
            std::fs::write(&p, text).expect("cannot write a base config");
        }
        dir
    })
}

/// `guider check FUZZ.toml`: [`guider::commands::load_plan`] on the fuzzer's bytes.
pub fn config(data: &[u8]) {
    let path = config_dir().join("fuzz.toml");
    std::fs::write(&path, data).expect("cannot write the fuzz input");
    let _ = guider::commands::load_plan(Some(&path));
}
