//! The fixed-timestep scheduler: `moved` events fire when the base is d_upd from the last firing,
//! `period` events every n ticks, and streams are consumed in time order.

use guider::commands::{eef, nav};

#[test]
fn moved_event_fires_at_d_upd_from_the_last_firing() {
    let d = crate::tmp();
    let dir = d.path();
    let map = guider::demo::write_map(dir, "w", &guider::demo::warehouse()).unwrap();
    // x = 0, 0.1, 0.2, 0.35 (fires: 0.35 ≥ 0.3), 0.5, 0.7 (fires: 0.35 from 0.35), 1.0 (fires: 0.3).
    let xs = [0.0, 0.1, 0.2, 0.35, 0.5, 0.7, 1.0];
    let mut csv = String::from("t,x,y,vx,vy\n");
    for (i, x) in xs.iter().enumerate() {
        csv += &format!("{},{x},0,0.5,0\n", i as f64 * 0.05);
    }
    let odom = dir.join("odom.csv");
    std::fs::write(&odom, csv).unwrap();
    let s = nav(&map, &odom, None, &dir.join("out")).unwrap();
    let times: Vec<f64> = s.peaks.iter().map(|p| p.0).collect();
    // Each sample is consumed at the first tick at or after it (0.15 s → tick 38 at 0.152 s).
    assert_eq!(times, vec![0.152, 0.252, 0.3]);
    // 0.3 s of odometry at Δt = 4 ms: ticks 0..=75.
    assert_eq!(s.ticks, 76);
}

#[test]
fn period_event_fires_every_n_ticks() {
    let d = crate::tmp();
    let dir = d.path();
    let cfg = dir.join("p.toml");
    std::fs::write(
        &cfg,
        format!(
            "extends = \"{}\"\n[events.every_100ms]\non = \"period\"\nperiod = 0.1\n[stages.eef]\ntrigger = \"every_100ms\"\n",
            crate::root().join("configs/guider.toml").display()
        ),
    )
    .unwrap();
    let obj = dir.join("o.json");
    guider::demo::write_objects(&obj, &guider::demo::table_objects()).unwrap();
    let tcp = dir.join("t.csv");
    guider::demo::write_tcp(
        &tcp,
        &guider::demo::reach([0.2, 0.0, 0.3], [0.6, 0.0, 0.1], 1.0, 0.0),
    )
    .unwrap();
    let s = eef(&obj, &tcp, Some(&cfg), &dir.join("out")).unwrap();
    let times: Vec<f64> = s.rows.iter().map(|r| r.0).collect();
    // 1.0 s of TCP at Δt = 4 ms is ticks 0..=250; every 25th tick fires: t = 0, 0.1, ..., 1.0.
    assert_eq!(times.len(), 11);
    for (i, t) in times.iter().enumerate() {
        assert!((t - i as f64 * 0.1).abs() < 1e-12, "{t}");
    }
}

#[test]
fn a_last_sample_between_two_ticks_is_consumed() {
    let d = crate::tmp();
    let dir = d.path();
    let map = guider::demo::write_map(dir, "w", &guider::demo::warehouse()).unwrap();
    let odom = dir.join("odom.csv");
    // 0.102 s is between ticks 25 (0.100 s) and 26 (0.104 s): the run must reach tick 26.
    std::fs::write(&odom, "t,x,y,vx,vy\n0,0,0,0.5,0\n0.102,0.5,0,0.5,0\n").unwrap();
    let s = nav(&map, &odom, None, &dir.join("out")).unwrap();
    assert_eq!(s.ticks, 27);
    assert_eq!(s.peaks.iter().map(|p| p.0).collect::<Vec<_>>(), vec![0.104]);
}
