//! One trial end to end (paper §"Experimental Tasks": navigation phase, scan, manipulation
//! phase): the operator drives to the goal region (reacting to navigation cues), presses the scan
//! button after the style's delay, the scan runs, teleoperation of the arm resumes and ends with
//! the grasp command. Everything is seeded from (seed, participant, task).

use serde_json::json;

use crate::arm::{manipulate, ArmSetup};
use crate::config::{ns, SimConfig};
use crate::error::SimError;
use crate::navigation::drive;
use crate::operator::Style;
use crate::scan::scan;
use crate::seed::TrialSeed;
use crate::task::Task;
use crate::trial::{Event, OdomState, RegionTruth, Trial};
use crate::truth::object_truths;
use crate::world::World;

/// Simulates participant `participant` (with style `style`) doing `task` in `world` under study
/// seed `seed`, with the default settings ([`SimConfig::default`]: odometry 20 Hz, TCP 250 Hz,
/// 640 × 480 images).
///
/// # Errors
/// [`SimError::TaskWorld`] when the task names a region or object the world lacks;
/// [`SimError::NoPath`] / [`SimError::Operator`] when the operator cannot finish;
/// [`SimError::Render`] for a scene the renderer refuses.
pub fn simulate(
    world: &World,
    task: &Task,
    style: &Style,
    participant: u32,
    seed: u64,
) -> Result<Trial, SimError> {
    simulate_with(world, task, style, participant, seed, &SimConfig::default())
}

/// [`simulate`] with explicit settings.
pub fn simulate_with(
    world: &World,
    task: &Task,
    style: &Style,
    participant: u32,
    seed: u64,
    cfg: &SimConfig,
) -> Result<Trial, SimError> {
    cfg.validate()?;
    style.validate("style", "")?;
    let resolved = task.resolve(world, participant)?;
    let ts = TrialSeed::new(seed, participant, task.name());
    let nav = drive(world, &style.nav, &resolved, &ts, cfg, participant)?;
    let odom_period = cfg.odom_period_ns();
    let scan_start = nav.contact_ns + ns(style.nav.scan_delay) / odom_period * odom_period;
    let scan_end = scan_start + ns(world.spec().scan.duration);
    let sensed = scan(world, nav.region, nav.rest, scan_start, cfg, &ts)?;
    let first_object = nav.object.clone().ok_or_else(|| SimError::Operator {
        participant,
        task: task.name().to_string(),
        message: "the manipulation phase starts without an object to reach for".into(),
    })?;
    let arm = manipulate(
        &ArmSetup {
            world,
            region: nav.region,
            rest: nav.rest,
            style,
            first_object: &first_object,
            cues: &resolved.arm_cues,
            start_ns: scan_end,
            period_ns: cfg.tcp_period_ns(),
            tail_ns: ns(cfg.tail),
        },
        &ts,
    )
    .map_err(|e| match e {
        SimError::Operator { message, .. } => SimError::Operator {
            participant,
            task: task.name().to_string(),
            message,
        },
        other => other,
    })?;

    // Odometry: the base rests from nav_contact to the end.
    let mut odom = nav.odom;
    let rest = nav.rest;
    let last_t = odom.last().map_or(0, |o| o.t_ns);
    let mut t = last_t + odom_period;
    while t <= arm.end_ns {
        odom.push(OdomState {
            t_ns: t,
            x: rest.x,
            y: rest.y,
            yaw: rest.yaw,
            vx_body: 0.0,
            vy_body: 0.0,
            wz: 0.0,
        });
        t += odom_period;
    }

    let region_name = world.regions()[nav.region].name.clone();
    let mut events = nav.events;
    events.push(Event {
        t_ns: scan_start,
        name: "scan_start".into(),
        detail: json!({
            "region": region_name,
            "views": sensed.views.len(),
            "view_t_ns": sensed.views.iter().map(|v| v.t_ns).collect::<Vec<_>>(),
        }),
    });
    events.push(Event {
        t_ns: scan_end,
        name: "scan_end".into(),
        detail: json!({ "region": region_name }),
    });
    events.extend(arm.events);
    events.sort_by_key(|e| e.t_ns);
    let mut truth = nav.truth;
    truth.extend(arm.truth);

    let scene = world.scene(nav.region).clone();
    let objects = object_truths(
        world,
        nav.region,
        &scene,
        &sensed.centroids,
        &sensed.snapshot_labels,
    );
    let regions = world
        .regions()
        .iter()
        .map(|r| RegionTruth {
            name: r.name.clone(),
            rect: r.rect,
            approach: [r.approach.x, r.approach.y, r.approach.yaw],
            table: r.table.clone(),
        })
        .collect();
    Ok(Trial {
        participant,
        style: style.name.clone(),
        task: task.name().to_string(),
        seed,
        world_name: world.name().to_string(),
        map: world.grid().clone(),
        regions,
        odom_period_ns: odom_period,
        tcp_period_ns: cfg.tcp_period_ns(),
        odom,
        tcp: arm.tcp,
        camera_mount: sensed.camera_mount,
        scan: sensed.views,
        snapshot: sensed.snapshot,
        snapshot_labels: sensed.snapshot_labels,
        events,
        truth,
        objects,
        scene,
        end_ns: arm.end_ns,
    })
}
