//! Same inputs and config → bit-identical outputs.

use guider::commands::{eef, nav};
use guider::demo::*;

#[test]
fn two_nav_runs_give_identical_bytes() {
    let d = crate::tmp();
    let dir = d.path();
    let map = write_map(dir, "w", &warehouse()).unwrap();
    let odom = dir.join("odom.csv");
    write_odom(
        &odom,
        &drive(
            &[[0.0, 0.0], approach_point([0.0, 0.0], &LANDMARKS[3])],
            0.6,
            2.0,
            20.0,
        ),
    )
    .unwrap();
    nav(&map, &odom, None, &dir.join("a")).unwrap();
    nav(&map, &odom, None, &dir.join("b")).unwrap();
    for f in [
        "belief.npy",
        "peaks.csv",
        "layers/motion.npy",
        "layers/synergy.npy",
        "belief.png",
    ] {
        let a = std::fs::read(dir.join("a").join(f)).unwrap();
        let b = std::fs::read(dir.join("b").join(f)).unwrap();
        assert!(a == b, "{f} differs between runs");
    }
}

#[test]
fn two_eef_runs_give_identical_bytes() {
    let d = crate::tmp();
    let dir = d.path();
    let obj = dir.join("o.json");
    write_objects(&obj, &table_objects()).unwrap();
    let tcp = dir.join("t.csv");
    write_tcp(&tcp, &reach([0.2, 0.1, 0.3], [0.6, 0.15, 0.1], 1.5, 0.3)).unwrap();
    eef(&obj, &tcp, None, &dir.join("a")).unwrap();
    eef(&obj, &tcp, None, &dir.join("b")).unwrap();
    assert_eq!(
        std::fs::read(dir.join("a/probs.csv")).unwrap(),
        std::fs::read(dir.join("b/probs.csv")).unwrap()
    );
}
