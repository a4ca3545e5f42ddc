//! Shared fixtures: the built-in world and the 25 study trials.

use std::sync::OnceLock;

use guider_sim::{defaults, simulate_with, ArmMode, SimConfig, Style, Trial, World};
use rayon::prelude::*;

/// The study seed of the shared trials.
pub const SEED: u64 = 2024;

/// Settings of the shared trials: 80 × 60 images (the renders are not what they test).
pub fn small() -> SimConfig {
    SimConfig {
        image_downscale: 8,
        ..SimConfig::default()
    }
}

/// The built-in warehouse.
pub fn world() -> &'static World {
    static W: OnceLock<World> = OnceLock::new();
    W.get_or_init(|| defaults::warehouse().expect("the built-in world loads"))
}

/// The built-in warehouse with `robot.arm_mode = "hand"`: the operator's tremor reaches the TCP.
pub fn hand_world() -> &'static World {
    static W: OnceLock<World> = OnceLock::new();
    W.get_or_init(|| {
        let mut spec = world().spec().clone();
        spec.robot.arm_mode = ArmMode::Hand;
        World::from_spec(spec).expect("the hand-mode world loads")
    })
}

/// Participants 1-5 × tasks T1-T5 in `world` (participant-major order).
fn simulate_study(world: &World) -> Vec<Trial> {
    let tasks = defaults::tasks().expect("built-in tasks load");
    let pairs: Vec<(u32, usize)> = (1..=5).flat_map(|p| (0..5).map(move |t| (p, t))).collect();
    pairs
        .par_iter()
        .map(|&(p, t)| {
            let style = Style::participant(p, SEED).expect("style");
            simulate_with(world, &tasks[t], &style, p, SEED, &small())
                .unwrap_or_else(|e| panic!("P{p} T{}: {e}", t + 1))
        })
        .collect()
}

/// Participants 1-5 × tasks T1-T5 (participant-major order) in the built-in world (the arm in
/// its default `"cartesian"` mode), simulated once (slow fixture: about 2-3 s in a debug build
/// on 2 cores; the tests that use it share it).
pub fn study() -> &'static [Trial] {
    static T: OnceLock<Vec<Trial>> = OnceLock::new();
    T.get_or_init(|| simulate_study(world()))
}

/// The same 25 trials with `robot.arm_mode = "hand"` ([`hand_world`]), simulated once.
pub fn hand_study() -> &'static [Trial] {
    static T: OnceLock<Vec<Trial>> = OnceLock::new();
    T.get_or_init(|| simulate_study(hand_world()))
}

/// The study trial of participant `p` (1-5) and task `t` (`"T1"` … `"T5"`).
pub fn trial(p: u32, t: &str) -> &'static Trial {
    study()
        .iter()
        .find(|x| x.participant == p && x.task == t)
        .expect("study trial")
}

/// The hand-mode study trial of participant `p` and task `t`.
pub fn hand_trial(p: u32, t: &str) -> &'static Trial {
    hand_study()
        .iter()
        .find(|x| x.participant == p && x.task == t)
        .expect("hand-mode study trial")
}
