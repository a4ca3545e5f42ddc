//! Issue 6, items 1–3 and 7 at the config level: sweeps expand into named variants, a new
//! `kind` under `extends` drops the base's plugin keys, `[defaults]` fills every stage that takes
//! a key, and the perception signature tells which variants may share perception.

use std::path::Path;

fn reg() -> &'static guider_core::Registry {
    guider::commands::registry().unwrap()
}

fn write(dir: &Path, name: &str, body: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    let base = crate::root().join("configs/guider.toml");
    std::fs::write(&p, format!("extends = \"{}\"\n{body}", base.display())).unwrap();
    p
}

fn param(plan: &guider_core::Plan, stage: &str, key: &str) -> toml::Value {
    plan.stages[plan.stage_index(stage).unwrap()].params[key].clone()
}

#[test]
fn sweeps_expand_into_the_cartesian_product_in_file_order() {
    let d = crate::tmp();
    let p = write(
        d.path(),
        "s.toml",
        "[stages.synergy]\nr_syn = { sweep = [0.1, 0.2] }\n[stages.motion_evidence]\nhorizons = { sweep = [[30.0], [5.0, 30.0]] }\nweights = [0.85, 0.85]\n",
    );
    // horizons [30.0] with two weights is invalid: the error names the variant's key.
    let e = guider_core::load_variants(&p, reg())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("s.toml") && e.contains("weights"), "{e}");
    let p = write(
        d.path(),
        "s.toml",
        "[stages.synergy]\nr_syn = { sweep = [0.1, 0.2] }\n[stages.motion_evidence]\nhorizons = { sweep = [[5.0, 30.0], [10.0, 30.0]] }\nweights = [0.85, 0.85]\n",
    );
    let v = guider_core::load_variants(&p, reg()).unwrap();
    let names: Vec<&str> = v.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "s:stages.synergy.r_syn=0.1,stages.motion_evidence.horizons=[5.0, 30.0]",
            "s:stages.synergy.r_syn=0.1,stages.motion_evidence.horizons=[10.0, 30.0]",
            "s:stages.synergy.r_syn=0.2,stages.motion_evidence.horizons=[5.0, 30.0]",
            "s:stages.synergy.r_syn=0.2,stages.motion_evidence.horizons=[10.0, 30.0]",
        ]
    );
    assert_eq!(param(&v[2].plan, "synergy", "r_syn").as_float(), Some(0.2));
    assert_eq!(
        param(&v[1].plan, "motion_evidence", "horizons"),
        toml::Value::Array(vec![10.0.into(), 30.0.into()])
    );
    // A file without a sweep is one variant named after its stem.
    let one = guider_core::load_variants(
        &crate::root().join("configs/ablations/no-motion.toml"),
        reg(),
    )
    .unwrap();
    assert_eq!(one.len(), 1);
    assert_eq!(one[0].name, "no-motion");
    // Outside `ablate` a sweep is an error at its line; malformed sweeps too.
    let e = guider_core::load_config(&p, reg())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("s.toml:3") && e.contains("guider ablate"), "{e}");
    for (body, want) in [
        (
            "[stages.synergy]\nr_syn = { sweep = 0.1 }\n",
            "expected an array",
        ),
        (
            "[stages.synergy]\nr_syn = { sweep = [] }\n",
            "at least one value",
        ),
        (
            "[stages.synergy]\nr_syn = { sweep = [0.1], step = 2 }\n",
            "only `sweep",
        ),
    ] {
        let p = write(d.path(), "m.toml", body);
        let e = guider_core::load_variants(&p, reg())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("m.toml:3") && e.contains(want), "{e}");
    }
}

#[test]
fn a_new_kind_drops_the_base_plugin_keys_and_keeps_the_wiring() {
    let plan =
        guider_core::load_config(&crate::root().join("configs/ablations/dbscan.toml"), reg())
            .unwrap();
    let s = &plan.stages[plan.stage_index("clusters").unwrap()];
    assert_eq!(s.spec.name, "perc.cluster_dbscan");
    assert!(!s.params.contains_key("min_cluster_size"));
    assert_eq!(s.params["eps"].as_float(), Some(0.01));
    assert_eq!(plan.events[s.trigger].name, "snapshot");
    let plane = plan.stage_index("plane").unwrap();
    assert_eq!(s.inputs, vec![("cloud", vec![plane])]);
}

#[test]
fn defaults_fill_every_stage_that_takes_the_key() {
    let d = crate::tmp();
    let base = guider_core::load_config(&crate::root().join("configs/guider.toml"), reg()).unwrap();
    let tool = crate::root().join("configs/tools/robotiq_2f85.toml");
    for st in ["bbox", "morph", "adv", "cascade"] {
        assert_eq!(
            Path::new(param(&base, st, "tool").as_str().unwrap()),
            tool,
            "{st}"
        );
    }
    // One line picks another tool file, resolved against the file that says it; a stage that
    // sets the key itself keeps its own.
    std::fs::create_dir_all(d.path().join("tools")).unwrap();
    std::fs::copy(&tool, d.path().join("tools/mine.toml")).unwrap();
    let p = write(
        d.path(),
        "t.toml",
        "[defaults]\ntool = \"tools/mine.toml\"\n[stages.adv]\ntool = \"\"\n",
    );
    let plan = guider_core::load_config(&p, reg()).unwrap();
    assert_eq!(
        Path::new(param(&plan, "bbox", "tool").as_str().unwrap()),
        d.path().join("tools/mine.toml")
    );
    assert_eq!(param(&plan, "adv", "tool").as_str(), Some(""));
    // A key no stage takes, or a bad value, is reported at `defaults`.
    let p = write(d.path(), "u.toml", "[defaults]\ntol = \"x.toml\"\n");
    let e = guider_core::load_config(&p, reg())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("u.toml:3") && e.contains("defaults.tol"), "{e}");
    let p = write(d.path(), "v.toml", "[defaults]\ntool = \"nope.toml\"\n");
    let e = guider_core::load_config(&p, reg())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("v.toml:3") && e.contains("defaults.tool"), "{e}");
}

#[test]
fn the_perception_signature_separates_what_changes_perception() {
    let load = |f: &str| {
        let mut p = guider_core::load_config(&crate::root().join(f), reg()).unwrap();
        p.compare.clear();
        let roots = p.readout_stages();
        p.retain_upstream_of(&roots);
        p
    };
    let sig = |p: &guider_core::Plan| p.signature(p.detections.unwrap());
    let base = load("configs/guider.toml");
    for same in [
        "no-synergy",
        "no-motion",
        "no-goal-bias",
        "no-low-evidence-cap",
    ] {
        assert_eq!(
            sig(&base),
            sig(&load(&format!("configs/ablations/{same}.toml"))),
            "{same}"
        );
    }
    for other in ["saliency-only", "dbscan", "no-bbox-check", "no-centre-bias"] {
        assert_ne!(
            sig(&base),
            sig(&load(&format!("configs/ablations/{other}.toml"))),
            "{other}"
        );
    }
    // A recorded answer replaces the object-list stage and everything only it needed.
    let mut p = load("configs/ablations/no-synergy.toml");
    let n = p.stages.len();
    let det = p.detections.unwrap();
    p.replace_with_recorded(det, Vec::new()).unwrap();
    assert!(p.stage_index("plane").is_none() && p.stage_index("cascade").is_none());
    assert_eq!(
        p.stages[p.detections.unwrap()].spec.name,
        "core.recorded_detections"
    );
    assert!(p.stage_index("eef").is_some() && p.stages.len() < n);
    assert!(p
        .replace_with_recorded(p.area.unwrap(), Vec::new())
        .is_err());
}
