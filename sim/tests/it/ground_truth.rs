//! Ground truth: the intended region and object switch exactly at the cues; the events come in
//! the order of the paper's protocol; every object on the goal table is listed with its true
//! feasibility and visible centroid.

use guider_sim::shape_extent::aabb;
use guider_sim::Trial;

use crate::common::{study, trial};

fn cues(t: &Trial) -> Vec<&guider_sim::Event> {
    t.events_named("cue").collect()
}

#[test]
fn truth_switches_exactly_at_every_cue() {
    for t in study() {
        let id = format!("P{} {}", t.participant, t.task);
        assert_eq!(t.truth[0].t_ns, 0, "{id}");
        let cs = cues(t);
        assert_eq!(t.truth.len(), cs.len() + 1, "{id}");
        for (change, cue) in t.truth[1..].iter().zip(&cs) {
            assert_eq!(change.t_ns, cue.t_ns, "{id}");
            assert_eq!(cue.detail["region"], change.region.as_str(), "{id}");
            assert_eq!(
                cue.detail["object"].as_str(),
                change.object.as_deref(),
                "{id}"
            );
            // Just before the cue the previous goal holds, at the cue the new one.
            let before = t.truth_at(cue.t_ns - 1).unwrap();
            assert_ne!(before, change, "{id}");
            assert_eq!(t.truth_at(cue.t_ns).unwrap(), change, "{id}");
        }
        assert!(t.truth.windows(2).all(|w| w[0].t_ns < w[1].t_ns), "{id}");
    }
}

fn goals(t: &Trial) -> Vec<(&str, Option<&str>)> {
    t.truth
        .iter()
        .map(|c| (c.region.as_str(), c.object.as_deref()))
        .collect()
}

#[test]
fn each_task_follows_its_script() {
    for p in 1..=5 {
        assert_eq!(goals(trial(p, "T1")), [("R3", Some("yellow_cube"))]);
        assert_eq!(
            goals(trial(p, "T2")),
            [("R4", None), ("R3", Some("yellow_cube"))]
        );
        assert_eq!(goals(trial(p, "T4")), [("R1", Some("drill"))]);
        assert_eq!(
            goals(trial(p, "T5")),
            [
                ("R1", None),
                ("R2", Some("coffee_can")),
                ("R2", Some("fruit"))
            ]
        );
        let cubes = ["yellow_cube", "blue_cube_left", "blue_cube_right"];
        let first = cubes[(p as usize - 1) % 3];
        let second = cubes[p as usize % 3];
        assert_eq!(
            goals(trial(p, "T3")),
            [("R3", Some(first)), ("R3", Some(second))]
        );
    }
    // The paper's example for T3: yellow → left blue (participant 1).
    assert_eq!(
        trial(1, "T3").truth[1].object.as_deref(),
        Some("blue_cube_left")
    );
}

#[test]
fn events_follow_the_protocol() {
    for t in study() {
        let id = format!("P{} {}", t.participant, t.task);
        let at = |n: &str| t.event(n).unwrap_or_else(|| panic!("{id}: no {n}")).t_ns;
        let (contact, s0, s1, grasp) = (
            at("nav_contact"),
            at("scan_start"),
            at("scan_end"),
            at("grasp_command"),
        );
        assert!(
            contact <= s0 && s0 < s1 && s1 < grasp && grasp < t.end_ns,
            "{id}"
        );
        assert_eq!(s1 - s0, 35_000_000_000, "{id}");
        assert!(t.events.windows(2).all(|w| w[0].t_ns <= w[1].t_ns), "{id}");
        assert_eq!(t.events.last().unwrap().name, "grasp_command", "{id}");
        // Navigation cues come at or before nav_contact, manipulation cues while the arm moves.
        for c in cues(t) {
            assert!(c.t_ns <= contact || (c.t_ns > s1 && c.t_ns < grasp), "{id}");
        }
        // A redirection upon arrival: the arrival and the cue at the same instant.
        if t.task == "T2" || t.task == "T5" {
            let arrival = t.event("arrival").unwrap();
            assert_eq!(arrival.t_ns, cues(t)[0].t_ns, "{id}");
            assert_eq!(
                arrival.detail["region"],
                if t.task == "T2" { "R4" } else { "R1" }
            );
        }
        assert_eq!(
            t.event("grasp_command").unwrap().detail["object"],
            t.truth.last().unwrap().object.as_deref().unwrap()
        );
    }
}

#[test]
fn goal_table_objects_have_their_feasibility_and_centroids() {
    let t = trial(3, "T5");
    let names: Vec<&str> = t.objects.iter().map(|o| o.name.as_str()).collect();
    assert_eq!(
        names,
        ["coffee_can", "fruit", "cereal_box", "soup_can", "orange"]
    );
    let get = |n: &str| t.objects.iter().find(|o| o.name == n).unwrap();
    assert!(!get("coffee_can").feasible && (get("coffee_can").min_width - 0.12).abs() < 1e-9);
    assert!(get("fruit").feasible && (get("fruit").min_width - 0.07).abs() < 1e-9);
    assert!(get("cereal_box").feasible);
    let t4 = trial(1, "T4");
    let drill = t4.objects.iter().find(|o| o.name == "drill").unwrap();
    assert!(drill.feasible && (drill.min_width - 0.08).abs() < 1e-9);
    assert!(
        !t4.objects
            .iter()
            .find(|o| o.name == "toolbox")
            .unwrap()
            .feasible
    );
    // Each visible centroid lies within its object's bounding box (visible surface points).
    for t in study() {
        for o in &t.objects {
            let i = t.scene.index_of(&o.name).unwrap();
            let [lo, hi] = aabb(&t.scene.objects[i]);
            if let Some(c) = o.centroid_map {
                assert!(o.visible_pixels > 0);
                for k in 0..3 {
                    assert!(
                        c[k] >= lo[k] - 1e-6 && c[k] <= hi[k] + 1e-6,
                        "{} {:?} {lo:?} {hi:?}",
                        o.name,
                        c
                    );
                }
            } else {
                assert_eq!(o.visible_pixels, 0);
            }
            assert!(o
                .grasp_point_map
                .iter()
                .zip(lo.iter().zip(&hi))
                .all(|(g, (a, b))| *g >= a - 1e-9 && *g <= b + 1e-9));
        }
    }
}

#[test]
fn labels_serialise_as_json() {
    let t = trial(1, "T2");
    let cue = t.event("cue").unwrap().to_json();
    assert_eq!(cue["name"], "cue");
    assert_eq!(cue["detail"]["cue"], "redirect_to_R3");
    assert_eq!(cue["t_ns"], t.truth[1].t_ns);
    let first = t.truth[0].to_json();
    assert_eq!(first["region"], "R4");
    assert!(first["object"].is_null());
    let o = t.objects[0].to_json();
    assert_eq!(o["name"], t.objects[0].name.as_str());
    assert_eq!(o["feasible"], t.objects[0].feasible);
}
