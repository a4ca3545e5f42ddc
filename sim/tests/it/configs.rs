//! Every configuration file loads; the built-in world has what the issue asks for; invalid files
//! are refused with an error naming the offending key.

use std::path::{Path, PathBuf};

use guider_core::grid::{CellClass, MapContext};
use guider_sim::shape_extent::min_horizontal_width;
use guider_sim::{defaults, ArmMode, Population, SimError, Task, World};

use crate::common::world;

/// The folder holding `worlds/`, `tasks/` and `operators/styles.toml`: the workspace's `configs/`.
fn configs_dir() -> PathBuf {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    here.join("../configs")
}

fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    out.sort();
    out
}

#[test]
fn every_config_file_loads_and_the_defaults_embed_them() {
    let dir = configs_dir();
    let worlds = toml_files(&dir.join("worlds"));
    assert!(!worlds.is_empty());
    for f in &worlds {
        let text = std::fs::read_to_string(f).unwrap();
        World::from_toml_str(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
    }
    let tasks = toml_files(&dir.join("tasks"));
    assert_eq!(tasks.len(), 5, "{tasks:?}");
    for f in &tasks {
        let text = std::fs::read_to_string(f).unwrap();
        let t = Task::from_toml_str(&text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert_eq!(f.file_stem().unwrap().to_string_lossy(), t.name());
        t.check_world(world()).unwrap();
        assert_eq!(defaults::task_toml(t.name()), Some(text.as_str()));
    }
    let ops = std::fs::read_to_string(dir.join("operators/styles.toml")).unwrap();
    Population::from_toml_str(&ops).unwrap();
    assert_eq!(defaults::OPERATORS_TOML, ops);
    let w = std::fs::read_to_string(dir.join("worlds/warehouse.toml")).unwrap();
    assert_eq!(defaults::WAREHOUSE_TOML, w);
    let e = defaults::task("T9").unwrap_err().to_string();
    assert!(e.contains("T1") && e.contains("T5"), "{e}");
}

/// `[map] object_max_extent` of the guider pipeline config.
fn pipeline_object_max_extent() -> f64 {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/guider.toml");
    let v: toml::Value = toml::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["map"]["object_max_extent"]
        .as_float()
        .expect("[map] object_max_extent")
}

#[test]
fn the_warehouse_map_is_classified_as_the_pipeline_will() {
    let w = world();
    let g = w.grid().geometry;
    assert_eq!((g.width, g.height, g.resolution), (820, 580, 0.05));
    // The map centre is the start, and free.
    let centre = [
        g.origin[0] + g.width as f64 * g.resolution / 2.0,
        g.origin[1] + g.height as f64 * g.resolution / 2.0,
    ];
    let s = w.spec().robot.start;
    assert_eq!([s.x, s.y], centre);
    assert_eq!(w.grid().occ[g.cell_at(s.x, s.y).unwrap()], 0);
    // Outside the known area the map is unknown.
    assert_eq!(w.grid().occ[0], -1);
    let extent = pipeline_object_max_extent();
    assert_eq!(w.spec().map.object_max_extent, extent);
    let ctx = MapContext::new(w.grid().clone(), extent);
    let class_at = |x: f64, y: f64| ctx.classes[g.cell_at(x, y).unwrap()];
    for t in &w.spec().tables {
        assert_eq!(
            class_at(t.rect.centre[0], t.rect.centre[1]),
            CellClass::Object,
            "{}",
            t.name
        );
    }
    for p in &w.spec().pallets {
        assert_eq!(
            class_at(p.rect.centre[0], p.rect.centre[1]),
            CellClass::Object,
            "{}",
            p.name
        );
    }
    for o in w.spec().shelves.iter().chain(&w.spec().walls) {
        assert_eq!(
            class_at(o.rect.centre[0], o.rect.centre[1]),
            CellClass::Wall,
            "{}",
            o.name
        );
    }
    let names: Vec<&str> = w.regions().iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["R1", "R2", "R3", "R4"]);
}

#[test]
fn the_region_scenes_hold_the_paper_objects() {
    let w = world();
    let scene = |r: usize| w.scene(r);
    let obj = |r: usize, n: &str| {
        let s = scene(r);
        s.objects[s.index_of(n).unwrap_or_else(|| panic!("{n} in region {r}"))].clone()
    };
    // R1: a drill among other tools.
    assert!(matches!(
        obj(0, "drill").shape,
        guider_render::Shape::Compound(_)
    ));
    assert!(w.object_names(0).len() >= 4);
    // R2: a coffee can too wide for the 85 mm gripper, a ~7 cm fruit beside it.
    let can = obj(1, "coffee_can");
    assert!(min_horizontal_width(&can) >= 0.10);
    let fruit = obj(1, "fruit");
    assert!(
        matches!(fruit.shape, guider_render::Shape::Sphere { radius } if (radius - 0.035).abs() < 1e-12)
    );
    let gap = (can.pose.translation.vector - fruit.pose.translation.vector)
        .xy()
        .norm();
    assert!(gap < 0.2, "{gap}");
    // R3: the yellow cube with blue cubes left and right as seen from the approach pose.
    let a = w.regions()[2].approach;
    let in_base = |n: &str| {
        let t = obj(2, n).pose.translation.vector;
        a.inverse_apply([t.x, t.y])
    };
    let (y, l, r) = (
        in_base("yellow_cube"),
        in_base("blue_cube_left"),
        in_base("blue_cube_right"),
    );
    assert!(
        l[1] > y[1] + 0.05 && r[1] < y[1] - 0.05,
        "{l:?} {y:?} {r:?}"
    );
    assert!((min_horizontal_width(&obj(2, "yellow_cube")) - 0.05).abs() < 1e-9);
    assert!(w.object_names(3).len() >= 3);
    // Every scene starts with its table top.
    for i in 0..4 {
        assert_eq!(scene(i).objects[0].name, w.regions()[i].table);
    }
}

fn world_err(text: &str) -> SimError {
    World::from_toml_str(text).expect_err("the world should be refused")
}

fn replace_once(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "`{from}` not in the world file");
    text.replacen(from, to, 1)
}

#[test]
fn invalid_worlds_name_the_key() {
    let w = defaults::WAREHOUSE_TOML;
    let cases: Vec<(String, &str)> = vec![
        (
            replace_once(w, "resolution = 0.05", "resolution = -0.05"),
            "map.resolution",
        ),
        (
            replace_once(
                w,
                "rect = [-19.8, 3.0, -11.0, 11.0]",
                "rect = [-19.8, 3.0, -11.0, 31.0]",
            ),
            "regions[0].rect",
        ),
        // The approach pose on the cube table.
        (
            replace_once(
                w,
                "approach = { x = 14.55, y = -7.0",
                "approach = { x = 15.3, y = -7.0",
            ),
            "regions[2].approach",
        ),
        // A tool pallet 2.4 m long is no longer a small object.
        (
            replace_once(
                w,
                "centre = [-15.5, 7.0], size = [0.8, 1.2]",
                "centre = [-15.5, 7.0], size = [0.8, 2.4]",
            ),
            "tables[0].rect",
        ),
        // A shelf row of 1.5 m would be classed as an object.
        (
            replace_once(w, "size = [1.0, 8.5]", "size = [1.0, 1.5]"),
            "shelves[0].rect",
        ),
        (
            replace_once(w, "clearance = 0.002", "clearance = 0.1"),
            "gripper.clearance",
        ),
        (
            replace_once(
                w,
                "start = { x = 0.0, y = 0.0",
                "start = { x = -6.0, y = 6.0",
            ),
            "robot.start",
        ),
        (
            replace_once(w, "object = \"drill\"", "object = \"drills\""),
            "regions[0].grasp_points[0].object",
        ),
        (
            replace_once(w, "table = \"food_table\"", "table = \"kitchen\""),
            "regions[1].table",
        ),
        (
            replace_once(w, "sigma_at_1m = 0.001", "sigma_at_1m = 0.5"),
            "scan.noise.sigma_at_1m",
        ),
        (
            replace_once(w, "dropout_random = 0.01", "dropout_random = 0.2"),
            "scan.noise.dropout_random",
        ),
        (
            replace_once(w, "shadow_baseline = 0.05", "shadow_baseline = nan"),
            "scan.noise.shadow_baseline",
        ),
        (
            replace_once(w, "blob_lift = [0.02, 0.06]", "blob_lift = [0.06, 0.02]"),
            "scan.artefacts.blob_lift",
        ),
        // The yellow cube floating 1 cm above the table.
        (
            replace_once(
                w,
                "translation = [15.4, -7.0, 0.745]",
                "translation = [15.4, -7.0, 0.755]",
            ),
            "regions[2].scene.objects[0].pose",
        ),
        // The toolbox pushed off the far edge of the tool pallet.
        (
            replace_once(
                w,
                "translation = [-15.7, 6.75, 0.66]",
                "translation = [-16.0, 6.75, 0.66]",
            ),
            "regions[0].scene.objects[4].pose",
        ),
    ];
    for (text, key) in cases {
        let e = world_err(&text);
        assert_eq!(e.key(), Some(key), "{e}");
    }
    // R3 walled off from the rest of the warehouse.
    let sealed = format!(
        "{w}\n[[walls]]\nname = \"seal_a\"\nrect = {{ centre = [15.4, -3.0], size = [8.8, 0.2] }}\n\n[[walls]]\nname = \"seal_b\"\nrect = {{ centre = [11.0, -8.4], size = [0.2, 10.8] }}\n"
    );
    let e = world_err(&sealed);
    assert_eq!(e.key(), Some("regions[2].approach"), "{e}");
    assert!(e.to_string().contains("cannot be reached"), "{e}");
    // The arm mode: "cartesian" (the default, as the file spells it) or "hand"; any other
    // value is refused with the valid ones.
    assert_eq!(world().spec().robot.arm_mode, ArmMode::Cartesian);
    let mode = "arm_mode = \"cartesian\"";
    let hand = World::from_toml_str(&replace_once(w, mode, "arm_mode = \"hand\"")).unwrap();
    assert_eq!(hand.spec().robot.arm_mode, ArmMode::Hand);
    let unset = World::from_toml_str(&replace_once(w, mode, "")).unwrap();
    assert_eq!(unset.spec().robot.arm_mode, ArmMode::Cartesian);
    let e = world_err(&replace_once(w, mode, "arm_mode = \"tremor\""));
    let msg = e.to_string();
    assert!(
        matches!(e, SimError::Parse { .. })
            && msg.contains("arm_mode")
            && msg.contains("`cartesian`")
            && msg.contains("`hand`"),
        "{e}"
    );
    // Unknown keys are refused by the parser, which names them.
    let e = world_err(&replace_once(w, "[map]\n", "[map]\ncolour = 3\n"));
    assert!(
        matches!(e, SimError::Parse { .. }) && e.to_string().contains("colour"),
        "{e}"
    );
}

#[test]
fn tasks_that_do_not_fit_the_world_name_the_key() {
    let t = Task::from_toml_str("name = \"X\"\n[start]\nregion = \"R9\"\nobject = \"drill\"\n")
        .unwrap();
    let e = t.check_world(world()).unwrap_err();
    assert_eq!(e.key(), Some("start.region"), "{e}");
    assert!(e.to_string().contains("R1"), "{e}");
    let t = Task::from_toml_str("name = \"X\"\n[start]\nregion = \"R1\"\nobject = \"fruit\"\n")
        .unwrap();
    let e = t.check_world(world()).unwrap_err();
    assert_eq!(e.key(), Some("start.object"), "{e}");
    assert!(e.to_string().contains("drill"), "{e}");
}

#[test]
fn the_scan_noise_is_the_realistic_sensor_and_older_tables_still_load() {
    use guider_render::DepthNoise;
    let w = defaults::WAREHOUSE_TOML;
    assert_eq!(world().spec().scan.noise, DepthNoise::realsense());
    let noise_of = |text: &str| {
        World::from_toml_str(text)
            .unwrap()
            .spec()
            .scan
            .noise
            .clone()
    };
    // A table that spells only the five keys of the D435i model (the world files written before
    // the sensor faults existed) loads, and the faults take their realistic defaults.
    let mut old = w.to_string();
    for key in [
        "dropout_random",
        "dropout_blob",
        "shadow_baseline",
        "flying_pixel",
    ] {
        let line = old
            .lines()
            .find(|l| l.starts_with(key))
            .unwrap()
            .to_string();
        old = replace_once(&old, &format!("{line}\n"), "");
    }
    assert!(!old.contains("flying_pixel") && old.contains("sigma_at_1m"));
    assert_eq!(noise_of(&old), DepthNoise::realsense());
    // No table at all: the same.
    let start = w.find("[scan.noise]").unwrap();
    let end = start + w[start..].find("\n\n").unwrap();
    assert_eq!(
        noise_of(&format!("{}{}", &w[..start], &w[end..])),
        DepthNoise::realsense()
    );
    // Switching the faults off gives the D435i model.
    let off = replace_once(
        &replace_once(
            &replace_once(w, "dropout_random = 0.01", "dropout_random = 0.0"),
            "shadow_baseline = 0.05",
            "shadow_baseline = 0.0",
        ),
        "flying_pixel = 0.2",
        "flying_pixel = 0.0",
    );
    let off = replace_once(&off, "dropout_blob = 3", "dropout_blob = 1");
    assert_eq!(noise_of(&off), DepthNoise::d435i());
    // A misspelt key is refused, named.
    let e = world_err(&replace_once(
        w,
        "flying_pixel = 0.2",
        "flying_pixels = 0.2",
    ));
    assert!(
        matches!(e, SimError::Parse { .. }) && e.to_string().contains("flying_pixels"),
        "{e}"
    );
}
