//! The simulated arm: TCP samples at 250 Hz from scan_end, consistent frames, reaches that end
//! within 2 cm of the intended object's grasp point, redirections that turn towards the new
//! object, a try above the too-wide coffee can; in the default `"cartesian"` arm mode no tremor
//! (the TCP is the minimum-jerk path), in `"hand"` mode tremor in the 8-12 Hz band, and
//! otherwise the simulator as it was before the mode existed, byte for byte.

use guider_sim::seed::TrialSeed;
use guider_sim::tremor::Tremor;
use guider_sim::{fingerprint, Style, Trial, TruthObject};

use crate::common::{hand_study, hand_trial, study, trial, SEED};

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn object<'a>(t: &'a Trial, name: &str) -> &'a TruthObject {
    t.objects.iter().find(|o| o.name == name).unwrap()
}

#[test]
fn tcp_stream_starts_at_scan_end_and_is_consistent() {
    for t in study() {
        let id = format!("P{} {}", t.participant, t.task);
        let s1 = t.event("scan_end").unwrap().t_ns;
        assert_eq!(t.tcp_period_ns, 4_000_000);
        assert_eq!(t.tcp[0].t_ns, s1, "{id}");
        for (j, s) in t.tcp.iter().enumerate() {
            assert_eq!(s.t_ns, s1 + j as i64 * 4_000_000, "{id}");
        }
        assert!(t.tcp.last().unwrap().t_ns <= t.end_ns);
        let rest = t.odom.last().unwrap();
        let (sn, cs) = rest.yaw.sin_cos();
        for s in &t.tcp {
            let [x, y, z] = s.p_base;
            let m = [rest.x + cs * x - sn * y, rest.y + sn * x + cs * y, z];
            assert!(dist(m, s.p_map) < 1e-9, "{id}");
            let q = s.q_base;
            assert!((q.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
            // The tool points down: R e_z = −e_z ⇔ q has no w or z component.
            assert!(q[2].abs() < 1e-12 && q[3].abs() < 1e-12, "{q:?}");
        }
    }
}

#[test]
fn the_tcp_ends_within_2_cm_of_the_intended_grasp_point() {
    let mut worst: f64 = 0.0;
    for t in study() {
        let id = format!("P{} {}", t.participant, t.task);
        let target = t.truth.last().unwrap().object.as_deref().unwrap();
        let g = object(t, target).grasp_point_map;
        let last = t.tcp.last().unwrap();
        let grasp_t = t.event("grasp_command").unwrap().t_ns;
        let at_grasp = t.tcp.iter().find(|s| s.t_ns == grasp_t).unwrap();
        for s in [last, at_grasp] {
            let d = dist(s.p_map, g);
            assert!(d < 0.02, "{id}: {d}");
            worst = worst.max(d);
        }
    }
    // The final errors are real (a few mm), not zero.
    assert!(worst > 0.001, "{worst}");
}

#[test]
fn a_late_redirection_turns_the_reach_towards_the_new_cube() {
    for p in 1..=5 {
        let t = trial(p, "T3");
        let first = t.truth[0].object.as_deref().unwrap();
        let second = t.truth[1].object.as_deref().unwrap();
        let (g1, g2) = (
            object(t, first).grasp_point_map,
            object(t, second).grasp_point_map,
        );
        let cue = t.event("cue").unwrap();
        let at = |time: i64| t.tcp.iter().find(|s| s.t_ns >= time).unwrap().p_map;
        let start = t.tcp[0].p_map;
        let at_cue = at(cue.t_ns);
        // By the cue the TCP has come most of the way towards the first cube...
        assert!(dist(at_cue, g1) < 0.6 * dist(start, g1), "P{p}");
        // ... then it ends at the second, which it had not been heading for.
        let end = t.tcp.last().unwrap().p_map;
        assert!(dist(end, g2) < 0.02 && dist(end, g1) > 0.08, "P{p}");
        // The reaction delay recorded with the cue passes before the TCP turns: until the
        // `reaction` event it keeps to the first plan, closing in on (or hovering over) the
        // first cube.
        let delay = cue.detail["reaction_delay_s"].as_f64().unwrap();
        let react = t.event("reaction").unwrap().t_ns;
        assert_eq!(react, cue.t_ns + (delay * 1e9).round() as i64, "P{p}");
        let horizontal = |a: [f64; 3], b: [f64; 3]| (a[0] - b[0]).hypot(a[1] - b[1]);
        for s in t
            .tcp
            .iter()
            .filter(|s| s.t_ns >= cue.t_ns && s.t_ns < react)
        {
            assert!(
                horizontal(s.p_map, g1) <= horizontal(at_cue, g1) + 0.01,
                "P{p}"
            );
        }
        // Afterwards it leaves the first cube for the second.
        let later = at(react + 1_500_000_000);
        assert!(horizontal(later, g2) < horizontal(later, g1), "P{p}");
    }
}

#[test]
fn the_coffee_can_is_tried_from_above_then_the_fruit_is_taken() {
    for p in 1..=5 {
        let t = trial(p, "T5");
        let can = object(t, "coffee_can");
        assert!(!can.feasible);
        let cue = t.events_named("cue").nth(1).unwrap();
        assert_eq!(cue.detail["object"], "fruit");
        let before: Vec<_> = t.tcp.iter().filter(|s| s.t_ns <= cue.t_ns).collect();
        let top = t.scene.objects[t.scene.index_of("coffee_can").unwrap()]
            .pose
            .translation
            .z
            + 0.08;
        // The operator went to the can and stayed above its top (the jaws cannot close around it).
        let closest = before
            .iter()
            .map(|s| {
                (s.p_map[0] - can.grasp_point_map[0]).hypot(s.p_map[1] - can.grasp_point_map[1])
            })
            .fold(f64::INFINITY, f64::min);
        assert!(closest < 0.02, "P{p}: {closest}");
        assert!(before.iter().all(|s| s.p_map[2] > top + 0.015), "P{p}");
        let g = object(t, "fruit").grasp_point_map;
        assert!(dist(t.tcp.last().unwrap().p_map, g) < 0.02);
    }
}

#[test]
fn in_hand_mode_tremor_shakes_the_resting_hand_at_8_to_12_hz() {
    for t in hand_study() {
        let id = format!("P{} {}", t.participant, t.task);
        let grasp = t.event("grasp_command").unwrap().t_ns;
        let hold: Vec<f64> = t
            .tcp
            .iter()
            .filter(|s| s.t_ns >= grasp)
            .map(|s| s.p_base[0])
            .collect();
        assert!(hold.len() >= 200, "{id}");
        let mean = hold.iter().sum::<f64>() / hold.len() as f64;
        let rms = (hold.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / hold.len() as f64).sqrt();
        // Sub-millimetre to millimetre (the styles' RMS is 0.3-0.8 mm).
        assert!(rms > 0.0001 && rms < 0.0015, "{id}: {rms}");
        let crossings = hold
            .windows(2)
            .filter(|w| (w[0] - mean).signum() != (w[1] - mean).signum())
            .count();
        let seconds = hold.len() as f64 * 0.004;
        let f = crossings as f64 / 2.0 / seconds;
        assert!((6.5..=13.5).contains(&f), "{id}: {f} Hz");
    }
}

#[test]
fn in_cartesian_mode_the_resting_tcp_is_exactly_still() {
    for t in study() {
        let id = format!("P{} {}", t.participant, t.task);
        let grasp = t.event("grasp_command").unwrap().t_ns;
        let hold: Vec<[f64; 3]> = t
            .tcp
            .iter()
            .filter(|s| s.t_ns >= grasp)
            .map(|s| s.p_base)
            .collect();
        assert!(hold.len() >= 200, "{id}");
        // Every sub-movement has ended: no tremor, no drift, the same bits for a second.
        assert!(hold.iter().all(|p| *p == hold[0]), "{id}");
        let hand = hand_trial(t.participant, &t.task);
        let shaken = hand.tcp.iter().filter(|s| s.t_ns >= grasp).count();
        assert_eq!(shaken, hold.len(), "{id}");
        assert!(
            hand.tcp
                .iter()
                .filter(|s| s.t_ns >= grasp)
                .any(|s| s.p_base != hold[0]),
            "{id}"
        );
    }
}

#[test]
fn hand_mode_adds_the_style_tremor_to_the_same_cartesian_path() {
    for t in study() {
        let id = format!("P{} {}", t.participant, t.task);
        let hand = hand_trial(t.participant, &t.task);
        // The same reaches, cues and reactions: only the TCP differs.
        assert_eq!(hand.events, t.events, "{id}");
        assert_eq!(hand.truth, t.truth, "{id}");
        assert_eq!(hand.odom, t.odom, "{id}");
        assert_eq!(hand.tcp.len(), t.tcp.len(), "{id}");
        let style = Style::participant(t.participant, SEED).unwrap();
        let tremor = Tremor::new(
            style.arm.tremor_rms,
            style.arm.tremor_frequency,
            &mut TrialSeed::new(SEED, t.participant, &t.task).stream("arm.tremor"),
        );
        let start = t.tcp[0].t_ns;
        let mut largest: f64 = 0.0;
        for (c, h) in t.tcp.iter().zip(&hand.tcp) {
            assert_eq!(c.t_ns, h.t_ns);
            let w = tremor.at((c.t_ns - start) as f64 * 1e-9);
            for k in 0..3 {
                // hand = cartesian + tremor, to rounding.
                assert!((h.p_base[k] - c.p_base[k] - w[k]).abs() < 1e-12, "{id}");
                largest = largest.max((h.p_base[k] - c.p_base[k]).abs());
            }
        }
        // The tremor is real: its peak exceeds its RMS σ and stays within 1.3 · 3 · σ √(2/3)
        // (three components per axis, envelope 1 ± 0.3).
        let sigma = style.arm.tremor_rms;
        let bound = 1.3 * 3.0 * sigma * (2.0f64 / 3.0).sqrt();
        assert!(
            largest > sigma && largest <= bound + 1e-12,
            "{id}: {largest}"
        );
    }
}

/// The 25 study trials' fingerprints before the arm modes and the `reaction` events existed
/// (commit a1477b2). Update them only on a deliberate change of the simulator.
const BEFORE_ARM_MODES: [(u32, &str, u64); 25] = [
    (1, "T1", 0x0e05_eebf_9d6a_8881),
    (1, "T2", 0x996a_1ca0_8c26_8e8a),
    (1, "T3", 0x6f07_e6f3_0ae8_49af),
    (1, "T4", 0x23de_7222_887f_ed93),
    (1, "T5", 0xc517_c8d7_7ca0_1ef8),
    (2, "T1", 0xb612_85d7_601c_4f81),
    (2, "T2", 0x8fbc_e1cf_c191_cec7),
    (2, "T3", 0x311e_14e2_376e_0611),
    (2, "T4", 0x251a_9535_eaed_311f),
    (2, "T5", 0xecca_f8c1_b346_7e53),
    (3, "T1", 0x2fd7_0d5d_d37c_a370),
    (3, "T2", 0x9d4c_5bdf_df43_eb9f),
    (3, "T3", 0x416e_d7e6_79af_e3e4),
    (3, "T4", 0x183a_bb4f_cadd_16d8),
    (3, "T5", 0xd047_3a5a_5f91_501c),
    (4, "T1", 0xe867_9817_022d_b2f4),
    (4, "T2", 0x2790_025d_e2e1_a6e7),
    (4, "T3", 0xa734_64d9_3e17_568f),
    (4, "T4", 0x38e0_3d18_d5b8_09d9),
    (4, "T5", 0xc57f_e716_bbf9_1599),
    (5, "T1", 0x456d_10b1_47b8_1cec),
    (5, "T2", 0xb8e5_0ea0_9f76_a9a2),
    (5, "T3", 0x47be_c0fa_6e2e_a2ec),
    (5, "T4", 0x92cc_ec58_7258_6d39),
    (5, "T5", 0x8887_02b4_3256_fd2c),
];

#[test]
fn hand_mode_is_the_simulator_before_the_arm_modes_byte_for_byte() {
    for (p, task, before) in BEFORE_ARM_MODES {
        // The old simulator had no `reaction` events; everything else is bit-identical.
        let mut t = hand_trial(p, task).clone();
        t.events.retain(|e| e.name != "reaction");
        assert_eq!(fingerprint(&t), before, "P{p} {task}");
    }
}
