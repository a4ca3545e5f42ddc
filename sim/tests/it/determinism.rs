//! Determinism is a feature: the same inputs and seed give a bit-identical trial on every run and
//! any thread count; another seed gives another trial.

use guider_sim::{defaults, fingerprint, simulate_with, Style};

use crate::common::{small, study, world, SEED};

#[test]
fn same_seed_same_trial_on_one_thread_and_two() {
    let task = defaults::task("T3").unwrap();
    let style = Style::participant(2, SEED).unwrap();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| simulate_with(world(), &task, &style, 2, SEED, &small()).unwrap())
    };
    let a = run(1);
    let b = run(2);
    assert_eq!(fingerprint(&a), fingerprint(&b));
    assert!(a == b, "field-by-field equality");
    // Record A == re-simulation of A (the shared study trial was built in a pool of its own).
    let shared = study()
        .iter()
        .find(|t| t.participant == 2 && t.task == "T3")
        .unwrap();
    assert_eq!(fingerprint(shared), fingerprint(&a));
}

#[test]
fn another_seed_gives_another_trial() {
    let task = defaults::task("T1").unwrap();
    let style = Style::participant(4, SEED).unwrap();
    let a = study()
        .iter()
        .find(|t| t.participant == 4 && t.task == "T1")
        .unwrap();
    let b = simulate_with(world(), &task, &style, 4, SEED + 1, &small()).unwrap();
    assert_ne!(fingerprint(a), fingerprint(&b));
    assert_ne!(a.odom, b.odom);
    // Same world and task: the same map and objects, only the operator's draws differ.
    assert_eq!(a.map, b.map);
    assert_eq!(a.scene, b.scene);
    // Participants are independent streams: every study trial differs from every other.
    let mut prints: Vec<u64> = study().iter().map(fingerprint).collect();
    prints.sort_unstable();
    prints.dedup();
    assert_eq!(prints.len(), 25);
}
