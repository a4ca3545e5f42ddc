//! Cue and reaction: every cue is answered by one `reaction` event at the instant the simulated
//! operator starts acting on it (the cue's time plus the reaction delay recorded with the cue, on
//! the odometry grid while driving, to the nanosecond at the arm), naming the goal the ground
//! truth switched to at the cue; before it the operator keeps to the old plan.

use guider_sim::{Event, Trial};

use crate::common::{study, trial};

/// The `reaction` events answering `cue` (matched by the cue's time).
fn answers<'a>(t: &'a Trial, cue: &Event) -> Vec<&'a Event> {
    t.events_named("reaction")
        .filter(|r| r.detail["cue_ns"].as_i64() == Some(cue.t_ns))
        .collect()
}

/// The reaction to the `i`-th cue of `t`.
fn reaction(t: &Trial, i: usize) -> (&Event, &Event) {
    let cue = t.events_named("cue").nth(i).expect("cue");
    let r = answers(t, cue);
    assert_eq!(r.len(), 1, "P{} {}: {r:?}", t.participant, t.task);
    (cue, r[0])
}

#[test]
fn every_cue_is_answered_once_at_the_cue_plus_its_recorded_delay() {
    let mut nav_cues = 0;
    let mut arm_cues = 0;
    for t in study() {
        let id = format!("P{} {}", t.participant, t.task);
        let contact = t.event("nav_contact").unwrap().t_ns;
        let cues: Vec<&Event> = t.events_named("cue").collect();
        assert_eq!(t.events_named("reaction").count(), cues.len(), "{id}");
        for (i, cue) in cues.iter().enumerate() {
            let (_, r) = reaction(t, i);
            let delay = cue.detail["reaction_delay_s"].as_f64().unwrap();
            let expected = if cue.t_ns <= contact {
                // Driving: the operator acts at the odometry tick nearest cue + delay.
                nav_cues += 1;
                let period = t.odom_period_ns;
                let ticks = (delay / (period as f64 * 1e-9)).round() as i64;
                cue.t_ns + ticks * period
            } else {
                // Reaching: the new sub-movement starts at cue + delay, to the nanosecond.
                arm_cues += 1;
                cue.t_ns + (delay * 1e9).round() as i64
            };
            assert_eq!(r.t_ns, expected, "{id}: cue {i}");
            assert!(r.t_ns >= cue.t_ns, "{id}");
            // It answers this cue and names the goal the truth switched to at the cue.
            assert_eq!(r.detail["cue"], cue.detail["cue"], "{id}");
            let change = &t.truth[i + 1];
            assert_eq!(change.t_ns, cue.t_ns, "{id}");
            assert_eq!(r.detail["region"], change.region.as_str(), "{id}");
            assert_eq!(
                r.detail["object"].as_str(),
                change.object.as_deref(),
                "{id}"
            );
        }
        // Events in time order.
        assert!(t.events.windows(2).all(|w| w[0].t_ns <= w[1].t_ns), "{id}");
    }
    // T2 and T5 have a navigation cue, T3 and T5 a manipulation cue: 5 participants each.
    assert_eq!((nav_cues, arm_cues), (10, 10));
}

#[test]
fn reactions_name_the_new_target_of_each_script() {
    let goal = |r: &Event| {
        (
            r.detail["region"].as_str().unwrap().to_string(),
            r.detail["object"].as_str().map(str::to_string),
        )
    };
    let g = |region: &str, object: &str| (region.to_string(), Some(object.to_string()));
    for p in 1..=5 {
        assert_eq!(goal(reaction(trial(p, "T2"), 0).1), g("R3", "yellow_cube"));
        let t3 = trial(p, "T3");
        let second = t3.truth[1].object.clone();
        assert_ne!(second, t3.truth[0].object);
        assert_eq!(goal(reaction(t3, 0).1), ("R3".to_string(), second));
        let t5 = trial(p, "T5");
        assert_eq!(goal(reaction(t5, 0).1), g("R2", "coffee_can"));
        assert_eq!(goal(reaction(t5, 1).1), g("R2", "fruit"));
        for task in ["T1", "T4"] {
            assert_eq!(trial(p, task).events_named("reaction").count(), 0);
        }
    }
}

#[test]
fn the_base_rests_at_r4_until_the_reaction_then_sets_off() {
    for p in 1..=5 {
        let t = trial(p, "T2");
        let (cue, r) = reaction(t, 0);
        let at = |time: i64| t.odom.iter().position(|o| o.t_ns == time).unwrap();
        let (i, j) = (at(cue.t_ns), at(r.t_ns));
        assert!(j > i, "P{p}: the reaction delay is at least one tick");
        // From the arrival cue up to the reaction tick the base stands exactly still...
        let rest = t.odom[i];
        for o in &t.odom[i..=j] {
            assert_eq!((o.x, o.y, o.yaw), (rest.x, rest.y, rest.yaw), "P{p}");
            assert_eq!((o.vx_body, o.vy_body, o.wz), (0.0, 0.0, 0.0), "P{p}");
        }
        // ... and the command computed at the reaction moves it by the next tick but one (the
        // first tick may only switch from turning on the spot to driving).
        let moved = |o: &guider_sim::OdomState| (o.x, o.y, o.yaw) != (rest.x, rest.y, rest.yaw);
        assert!(moved(&t.odom[j + 1]) || moved(&t.odom[j + 2]), "P{p}");
    }
}

#[test]
fn the_arm_holds_at_the_can_until_the_reaction_then_lifts() {
    for p in 1..=5 {
        let t = trial(p, "T5");
        let (cue, r) = reaction(t, 1);
        assert_eq!(cue.detail["object"], "fruit");
        let held: Vec<_> = t
            .tcp
            .iter()
            .filter(|s| s.t_ns >= cue.t_ns && s.t_ns <= r.t_ns)
            .collect();
        assert!(held.len() > 10, "P{p}: {}", held.len());
        // Trying the can, the Cartesian TCP is exactly still until the reaction...
        assert!(held.iter().all(|s| s.p_base == held[0].p_base), "P{p}");
        // ... and the first sample after it is already on the way up.
        let next = t.tcp.iter().find(|s| s.t_ns > r.t_ns).unwrap();
        assert!(next.p_base[2] > held[0].p_base[2], "P{p}");
        assert!(next.p_base[2] - held[0].p_base[2] < 1e-4, "P{p}");
    }
}
