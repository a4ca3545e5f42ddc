//! guider's integration tests: one binary, a module per topic.

mod ablate;
mod cli;
mod config_fuzz;
mod configs;
mod determinism;
mod docs;
mod evaluate;
mod external_plugin;
mod nav_e2e;
mod nav_eager;
mod nav_props;
mod onnx;
mod perceive;
mod recording;
mod registry;
mod scheduler;
mod suction;
mod variants;

/// A fresh temporary folder.
pub fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

/// The repository root.
pub fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}
