//! guider's integration tests: one binary, a module per topic.

mod ablate;
mod atomic_outputs;
mod bad_inputs;
mod cli;
mod config_fuzz;
mod configs;
mod determinism;
mod docs;
mod evaluate;
mod external_plugin;
mod fuzz_corpus;
mod golden;
mod installed;
mod intent_mcap;
mod learned_forecast;
mod mcap_flips;
mod nav_e2e;
mod nav_eager;
mod nav_props;
mod onnx;
mod perceive;
mod perceive_faults;
mod perceive_tape_roll;
mod perception_bench;
mod pose_stability;
mod progress;
mod readout;
mod realsense;
mod recording;
mod registry;
mod reliability;
mod scheduler;
mod shards;
mod slurm;
mod stepping;
mod suction;
mod u2net_real;
mod variants;

/// A fresh temporary folder.
pub fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("temp dir")
}

/// The Python interpreter the tests run (the reference MCAP readers, ONNX model building, the
/// model fetcher): `GUIDER_PYTHON` if set, else the project's `.venv` (which the README's test
/// command creates), else `python3` on the PATH.
pub fn python() -> std::process::Command {
    let venv = root().join(".venv/bin/python3");
    std::process::Command::new(
        match std::env::var_os("GUIDER_PYTHON").filter(|p| !p.is_empty()) {
            Some(p) => p.into(),
            None if venv.exists() => venv,
            None => std::path::PathBuf::from("python3"),
        },
    )
}

/// Whether the test Python ([`python`]) can `import` the comma-separated `modules`. False
/// (after printing why) when it cannot and GUIDER_SKIP_PYTHON=1; else a missing module panics
/// with how to install it.
pub fn python_ready(modules: &str) -> bool {
    let ok = python()
        .args(["-c", &format!("import {modules}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if ok {
        return true;
    }
    if std::env::var("GUIDER_SKIP_PYTHON").as_deref() == Ok("1") {
        eprintln!("skipped: the test Python cannot import {modules} and GUIDER_SKIP_PYTHON=1");
        return false;
    }
    panic!(
        "the test Python (crate::python: GUIDER_PYTHON, .venv, python3) cannot import {modules}: run the README's test command, which installs tests/requirements.txt into .venv (or set GUIDER_SKIP_PYTHON=1)"
    );
}

/// The repository root.
pub fn root() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the perception stages of `config` (the built-in pipeline when `None`), the pooling and
/// what it reads, on one rendered frame seen by `camera`.
pub fn perceive_frame(
    frame: &guider_render::Rendered,
    camera: &guider_render::Camera,
    config: Option<&std::path::Path>,
) -> guider_core::Pipeline {
    let mut plan = guider::commands::load_plan(config).unwrap();
    let pool = plan.stage_index("pool").unwrap();
    plan.retain_upstream_of(&[pool]);
    let snap = std::sync::Arc::new(guider_core::perception::Snapshot {
        t_ns: 0,
        rgb: frame.rgb.clone(),
        depth: frame.depth.clone(),
        intrinsics: camera.intrinsics,
        pose: camera.pose,
    });
    guider_eval::perceive::run_snapshot(plan, snap).unwrap()
}

/// Simulates short T1 trials (images downscaled 4×) for participants 1 and 5 into `dir`
/// (`P<k>_T1.mcap`).
pub fn short_trials(dir: &std::path::Path) {
    short_trials_of(dir, &[1, 5]);
}

/// [`short_trials`] for the participants `who`.
pub fn short_trials_of(dir: &std::path::Path, who: &[u32]) {
    std::fs::create_dir_all(dir).unwrap();
    let world = guider_sim::defaults::warehouse().unwrap();
    let task = guider_sim::defaults::task("T1").unwrap();
    let cfg = guider_sim::SimConfig {
        image_downscale: 4,
        ..Default::default()
    };
    for &k in who {
        let style = guider_sim::Style::participant(k, 0).unwrap();
        let t = guider_sim::simulate_with(&world, &task, &style, k, 0, &cfg).unwrap();
        guider::record::write_trial(&t, &dir.join(format!("P{k}_T1.mcap"))).unwrap();
    }
}
