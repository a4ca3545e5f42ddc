//! No config makes guider panic: random edits of the default config either load or fail with a
//! one-line error that names a key or a file.


use guider::commands::{registry, DEFAULT_CONFIG};
use proptest::prelude::*;

fn value_strategy() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("\"text\"".to_string()),
        Just("[]".to_string()),
        Just("[1.0, \"x\"]".to_string()),
        Just("{ a = 1 }".to_string()),
        Just("true".to_string()),
        (-1e12f64..1e12).prop_map(|v| format!("{v:?}")),
        (-5i64..5).prop_map(|v| v.to_string()),
        (0.0f64..2.0).prop_map(|v| format!("{v:?}")),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]
    #[test]
    fn random_edits_never_panic(
        stage in prop::sample::select(vec!["base", "motion_evidence", "motion", "synergy", "map", "tcp_kinematics", "eef", "scheduler", "map_section", "events.nav_update", "readout"]),
        key in prop::sample::select(vec!["gamma_free", "r_infl", "horizons", "weights", "d_max", "gamma_decay", "lambda", "beta", "r_syn", "eta0", "eta_cap", "peak_on_occupied", "top_k", "tau", "p_max", "kind", "trigger", "inputs", "enabled", "dt", "distance", "on", "area", "regions", "visit", "unknown_key"]),
        value in value_strategy(),
    ) {
        let section = match stage {
            "scheduler" | "readout" => stage.to_string(),
            "map_section" => "map".to_string(),
            s if s.starts_with("events.") => s.to_string(),
            s => format!("stages.{s}"),
        };
        let dir = crate::tmp();
        std::fs::write(dir.path().join("guider.toml"), DEFAULT_CONFIG).unwrap();
        let text = format!("extends = \"guider.toml\"\n[{section}]\n{key} = {value}\n");
        let path = dir.path().join("fuzz.toml");
        let reg = registry().unwrap();
        match guider_core::load_config_str(&text, &path, reg) {
            Ok(plan) => {
                let _ = plan.describe();
                // A valid config must also run without panicking on a small scene.
                let _ = run_small(plan);
            }
            Err(e) => {
                let m = e.to_string();
                prop_assert!(!m.contains('\n'), "multi-line: {}", m);
                prop_assert!(m.contains("fuzz.toml") || m.contains("guider.toml"), "{}", m);
            }
        }
    }
}

fn run_small(plan: guider_core::Plan) -> Result<u64, guider_core::RunError> {
    use guider_core::*;
    let g = GridGeometry { width: 40, height: 40, resolution: 0.05, origin: [0.0, 0.0] };
    let mut occ = vec![0i8; g.len()];
    occ[20 * 40 + 20] = 1;
    let map = MapContext::new(OccupancyGrid { geometry: g, occ }, plan.map.object_max_extent);
    let objects = guider::demo::table_objects();
    let odom: Vec<OdomSample> = (0..20)
        .map(|k| OdomSample { t_ns: k * 50_000_000, x: 0.1 * k as f64, y: 0.1 * k as f64, vx: 0.5, vy: 0.5 })
        .collect();
    let tcp = guider::demo::reach([0.2, 0.0, 0.3], [0.6, 0.0, 0.1], 0.2, 0.0);
    let streams = Streams::new(odom, tcp).unwrap();
    let mut p = Pipeline::new(plan);
    if p.setup(Some(&map), Some(&objects)).is_err() {
        return Ok(0);
    }
    p.run(&streams, |_, _| Ok::<(), RunError>(()))
}
