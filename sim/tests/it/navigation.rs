//! The simulated base: it never overlaps an occupied (or unknown) cell, arrives inside the goal
//! region at the approach pose, its odometry is regular and consistent, and it rests after
//! `nav_contact`.

use guider_sim::Trial;

use crate::common::{study, world};

/// The exact distance from (x, y) to the nearest non-free cell square of the trial's own map,
/// searched within `limit` (independent of the simulator's clearance code).
fn distance_to_obstacles(t: &Trial, x: f64, y: f64, limit: f64) -> f64 {
    let g = t.map.geometry;
    let (r0, r1, c0, c1) = g.window(x, y, limit + g.resolution).unwrap();
    let mut best = limit;
    for r in r0..=r1 {
        for c in c0..=c1 {
            let i = r * g.width + c;
            if t.map.occ[i] != 0 {
                let [cx, cy] = g.centre(i);
                let dx = ((x - cx).abs() - g.resolution / 2.0).max(0.0);
                let dy = ((y - cy).abs() - g.resolution / 2.0).max(0.0);
                best = best.min(dx.hypot(dy));
            }
        }
    }
    best
}

#[test]
fn the_robot_never_touches_an_obstacle() {
    let radius = world().spec().robot.radius;
    let mut closest = f64::INFINITY;
    for t in study() {
        for o in &t.odom {
            let cell = t.map.geometry.cell_at(o.x, o.y).unwrap();
            assert_eq!(
                t.map.occ[cell], 0,
                "P{} {} at {} ns",
                t.participant, t.task, o.t_ns
            );
            let d = distance_to_obstacles(t, o.x, o.y, 1.0);
            assert!(
                d >= radius - 1e-9,
                "P{} {}: footprint overlaps at ({}, {}): {d}",
                t.participant,
                t.task,
                o.x,
                o.y
            );
            closest = closest.min(d);
        }
    }
    // The operators do drive close to things (the tables they stop at).
    assert!(closest < radius + 0.2, "{closest}");
}

#[test]
fn the_robot_arrives_inside_the_goal_region_at_its_approach_pose() {
    for t in study() {
        let id = format!("P{} {}", t.participant, t.task);
        let goal = &t.truth.last().unwrap().region;
        let r = t.regions.iter().find(|r| &r.name == goal).unwrap();
        let contact = t.event("nav_contact").unwrap();
        let at = t.odom.iter().find(|o| o.t_ns == contact.t_ns).unwrap();
        let last = t.odom.last().unwrap();
        for o in [at, last] {
            assert!(
                o.x >= r.rect[0] && o.x <= r.rect[2] && o.y >= r.rect[1] && o.y <= r.rect[3],
                "{id}"
            );
            let d = (o.x - r.approach[0]).hypot(o.y - r.approach[1]);
            // Within the loosest style's docking tolerance (6 cm).
            assert!(d <= 0.06 + 1e-9, "{id}: {d}");
            let dyaw = guider_sim::pose2::wrap_angle(o.yaw - r.approach[2]);
            assert!(dyaw.abs() <= 0.04 + 1e-9, "{id}: {dyaw}");
        }
        assert_eq!(contact.detail["region"], goal.as_str());
    }
}

#[test]
fn odometry_is_regular_consistent_and_rests_after_contact() {
    for t in study() {
        let id = format!("P{} {}", t.participant, t.task);
        assert_eq!(t.odom_period_ns, 50_000_000);
        for (k, o) in t.odom.iter().enumerate() {
            assert_eq!(o.t_ns, k as i64 * 50_000_000, "{id}");
        }
        assert!(
            t.odom.last().unwrap().t_ns <= t.end_ns
                && t.odom.last().unwrap().t_ns + 50_000_000 > t.end_ns
        );
        // Positions integrate the body velocities: over one period the displacement is the
        // rotated mean velocity times Δt, to second order.
        for w in t.odom.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            let yaw = a.yaw + guider_sim::pose2::wrap_angle(b.yaw - a.yaw) / 2.0;
            let (vx, vy) = ((a.vx_body + b.vx_body) / 2.0, (a.vy_body + b.vy_body) / 2.0);
            let (s, c) = yaw.sin_cos();
            let dx = (c * vx - s * vy) * 0.05;
            let dy = (s * vx + c * vy) * 0.05;
            let blocked = b.vx_body == 0.0 && b.vy_body == 0.0;
            if !blocked {
                assert!(
                    ((b.x - a.x) - dx).hypot((b.y - a.y) - dy) < 2e-4,
                    "{id} at {}",
                    a.t_ns
                );
            }
            assert!(
                (guider_sim::pose2::wrap_angle(b.yaw - a.yaw) - (a.wz + b.wz) / 2.0 * 0.05).abs()
                    < 1e-9,
                "{id}"
            );
        }
        let contact = t.event("nav_contact").unwrap().t_ns;
        let rest: Vec<_> = t.odom.iter().filter(|o| o.t_ns >= contact).collect();
        assert!(
            rest.iter()
                .all(|o| o.speed() == 0.0 && o.wz == 0.0 && o.x == rest[0].x && o.y == rest[0].y),
            "{id}"
        );
    }
}

#[test]
fn trajectories_are_like_a_person_driving() {
    for t in study() {
        let id = format!("P{} {}", t.participant, t.task);
        let contact = t.event("nav_contact").unwrap().t_ns;
        let nav: Vec<_> = t.odom.iter().filter(|o| o.t_ns <= contact).collect();
        // Mostly forward driving (an omnidirectional base, but people steer it like a car).
        let fwd: f64 = nav.iter().map(|o| o.vx_body.abs()).sum();
        let lat: f64 = nav.iter().map(|o| o.vy_body.abs()).sum();
        assert!(lat < 0.05 * fwd, "{id}: {lat} vs {fwd}");
        // Accelerations bounded by the styles' limits (0.6 m/s² at most).
        for w in nav.windows(2) {
            let dv = (w[1].vx_body - w[0].vx_body).hypot(w[1].vy_body - w[0].vy_body);
            assert!(
                dv <= 0.6 * 0.05 + 1e-9 || w[1].speed() == 0.0,
                "{id} at {}: {dv}",
                w[0].t_ns
            );
        }
        // The heading rate is noisy: its sign changes many times while cruising.
        let flips = nav
            .windows(2)
            .filter(|w| w[0].speed() > 0.1 && w[0].wz.signum() != w[1].wz.signum())
            .count();
        assert!(flips > 20, "{id}: {flips}");
    }
}

#[test]
fn careful_styles_keep_further_from_shelves() {
    // Participant 1 weighs clearance (w_c = 8, c* = 1.5 m), participant 3 hardly (0.5, 0.8 m):
    // measured on the trajectories, 1 drives further from obstacles while cruising.
    let mean_clearance = |p: u32| {
        let (mut sum, mut n) = (0.0, 0usize);
        for t in study().iter().filter(|t| t.participant == p) {
            let contact = t.event("nav_contact").unwrap().t_ns;
            for o in t
                .odom
                .iter()
                .filter(|o| o.t_ns <= contact && o.speed() > 0.1)
            {
                sum += world().clearance().clearance(o.x, o.y).min(3.0);
                n += 1;
            }
        }
        sum / n as f64
    };
    let (careful, hurried) = (mean_clearance(1), mean_clearance(3));
    eprintln!("mean clearance: participant 1 {careful:.3} m, participant 3 {hurried:.3} m");
    assert!(careful > 1.1 * hurried, "{careful} vs {hurried}");
}
