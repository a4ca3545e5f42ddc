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
        Just("1e-300".to_string()),
        Just("1e300".to_string()),
        Just("-0.0".to_string()),
        Just("9223372036854775807".to_string()),
        (-1e12f64..1e12).prop_map(|v| format!("{v:?}")),
        (-5i64..5).prop_map(|v| v.to_string()),
        (0.0f64..2.0).prop_map(|v| format!("{v:?}")),
    ]
}

const SECTIONS: [&str; 11] = [
    "base",
    "motion_evidence",
    "motion",
    "synergy",
    "map",
    "tcp_kinematics",
    "eef",
    "scheduler",
    "map_section",
    "events.nav_update",
    "readout",
];
const KEYS: [&str; 30] = [
    "gamma_free",
    "r_infl",
    "horizons",
    "weights",
    "d_max",
    "dt_pred",
    "evidence_at",
    "gamma_decay",
    "lambda",
    "beta",
    "r_syn",
    "eta0",
    "eta_cap",
    "peak_on_occupied",
    "top_k",
    "tau",
    "p_max",
    "p_cap",
    "low_evidence",
    "kind",
    "trigger",
    "inputs",
    "enabled",
    "dt",
    "distance",
    "on",
    "area",
    "regions",
    "visit",
    "unknown_key",
];

/// Keys that belong to their section, so most edited configs are valid and then run.
const OWN_KEYS: [(&str, &str); 24] = [
    ("stages.base", "gamma_free"),
    ("stages.base", "r_infl"),
    ("stages.base", "gamma_obj"),
    ("stages.motion_evidence", "d_max"),
    ("stages.motion_evidence", "dt_pred"),
    ("stages.motion_evidence", "horizons"),
    ("stages.motion", "gamma_decay"),
    ("stages.motion", "lambda"),
    ("stages.synergy", "beta"),
    ("stages.synergy", "r_syn"),
    ("stages.synergy", "eta0"),
    ("stages.synergy", "eta_inc"),
    ("stages.synergy", "gamma_syn"),
    ("stages.eef", "top_k"),
    ("stages.eef", "tau"),
    ("stages.eef", "p_max"),
    ("stages.eef", "alpha_g"),
    ("stages.eef", "delta"),
    ("stages.eef", "r_g"),
    ("stages.eef", "kappa"),
    ("scheduler", "dt"),
    ("events.nav_update", "distance"),
    ("map", "object_max_extent"),
    ("stages.eef", "beta_top"),
];

fn edit_strategy() -> impl Strategy<Value = (String, &'static str, String)> {
    let own = (
        0..OWN_KEYS.len(),
        prop_oneof![
            (0.0f64..1.0).prop_map(|v| format!("{v:?}")),
            (0.0f64..50.0).prop_map(|v| format!("{v:?}")),
            Just("1e-300".to_string()),
            Just("1e300".to_string()),
            Just("0".to_string()),
            Just("1".to_string()),
            Just("[1e-9, 1e9, 1e12]".to_string()),
        ],
    )
        .prop_map(|(i, v)| (OWN_KEYS[i].0.to_string(), OWN_KEYS[i].1, v));
    let any = (0..SECTIONS.len(), 0..KEYS.len(), value_strategy())
        .prop_map(|(s, k, v)| (section_name(SECTIONS[s]), KEYS[k], v));
    prop_oneof![4 => own, 1 => any]
}

fn section_name(s: &str) -> String {
    match s {
        "scheduler" | "readout" => s.to_string(),
        "map_section" => "map".to_string(),
        s if s.starts_with("events.") => s.to_string(),
        s => format!("stages.{s}"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]
    #[test]
    fn random_edits_never_panic(
        edits in proptest::collection::vec(edit_strategy(), 1..5),
    ) {
        // Group the edits by section (a TOML table may be opened once), last value of a key wins.
        let mut by_section: std::collections::BTreeMap<String, std::collections::BTreeMap<&str, String>> = Default::default();
        for (section, k, v) in &edits {
            by_section.entry(section.clone()).or_default().insert(k, v.clone());
        }
        let mut text = String::from("extends = \"guider.toml\"\n");
        for (section, kv) in &by_section {
            text += &format!("[{section}]\n");
            for (k, v) in kv {
                text += &format!("{k} = {v}\n");
            }
        }
        let dir = crate::tmp();
        std::fs::write(dir.path().join("guider.toml"), DEFAULT_CONFIG).unwrap();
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
    let g = GridGeometry {
        width: 40,
        height: 40,
        resolution: 0.05,
        origin: [0.0, 0.0],
    };
    let mut occ = vec![0i8; g.len()];
    occ[20 * 40 + 20] = 1;
    let map = MapContext::new(
        OccupancyGrid { geometry: g, occ },
        plan.map.object_max_extent,
    );
    let objects = guider::demo::table_objects();
    let odom: Vec<OdomSample> = (0..20)
        .map(|k| OdomSample {
            t_ns: k * 50_000_000,
            x: 0.1 * k as f64,
            y: 0.1 * k as f64,
            vx: 0.5,
            vy: 0.5,
            yaw: None,
        })
        .collect();
    let tcp = guider::demo::reach([0.2, 0.0, 0.3], [0.6, 0.0, 0.1], 0.2, 0.0);
    let streams = Streams::new(odom, tcp).unwrap();
    let mut p = Pipeline::new(plan);
    if p.setup(Some(&map), Some(&objects)).is_err() {
        return Ok(0);
    }
    p.run(&streams, |_, _| Ok::<(), RunError>(()))
}
