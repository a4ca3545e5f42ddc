//! The library's stepping interface against the batch run (issue 15, item 7): a recording fed
//! to the pipeline one observation at a time (`Pipeline::feed` / `Pipeline::step`) gives the
//! timeline of `guider replay` (the library's `run_recording`), byte for byte.

use guider_eval::replay::{read_trial, replay_plan_fed, run_recording, write_outputs};

#[test]
fn a_recording_fed_one_observation_at_a_time_gives_the_batch_timeline() {
    let dir = crate::tmp();
    crate::short_trials(dir.path());
    let trial = dir.path().join("P1_T1.mcap");
    let plan = guider::commands::load_plan(None).unwrap();
    let cfg = guider_eval::metrics::MetricsConfig::from_plan(&plan).unwrap();
    let rec = read_trial(&trial, &plan).unwrap();
    // The one-call facade on the file, against the recording fed one observation at a time.
    let batch = run_recording(&trial, plan.fresh().unwrap()).unwrap();
    let stepped = replay_plan_fed(&rec, plan, &trial, guider_core::Feed::Stepped).unwrap();
    // The trial is long enough to perceive objects and to predict some.
    assert!(
        batch.timeline.len() > 1000,
        "{} ticks",
        batch.timeline.len()
    );
    assert!(!batch.objects.is_empty());
    assert!(batch.timeline.iter().any(|r| r.object.is_some()));
    assert!(batch.timeline.iter().any(|r| r.nav_region.is_some()));
    assert_eq!(stepped.timeline, batch.timeline);
    assert_eq!(stepped.objects, batch.objects);
    assert_eq!(stepped.beliefs, batch.beliefs);
    let (a, b) = (dir.path().join("batch"), dir.path().join("stepped"));
    write_outputs(&batch, &a, &cfg).unwrap();
    write_outputs(&stepped, &b, &cfg).unwrap();
    for f in ["timeline.csv", "baselines.csv", "metrics.json"] {
        let (x, y) = (std::fs::read(a.join(f)), std::fs::read(b.join(f)));
        assert!(x.is_ok() || f == "baselines.csv", "{f} missing");
        assert!(
            x.ok() == y.ok(),
            "{f} differs between the batch and the stepped run"
        );
    }
}
