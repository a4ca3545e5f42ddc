//! The navigation phase of a simulated operator (paper §"Experimental Tasks": drive from the map
//! centre to the instructed region, possibly redirected by a verbal cue): plans a route, follows
//! it like a person, pauses to look around, reacts late to cues, overshoots the stop and corrects,
//! and records the base odometry at the control rate.
//!
//! The operator is a state machine stepped every odometry period:
//! - **wait** (before the start and while a cue sinks in);
//! - **align**: turn on the spot towards the route when it lies more than 70° off the heading,
//!   until within 15°;
//! - **cruise**: pure pursuit ([`crate::follower`]) with the style's speed, an
//!   Ornstein-Uhlenbeck heading-rate noise and speed fluctuation ([`crate::ou_process`]);
//!   within `planner_margin + 0.1` m of the footprint's limit the lookahead shrinks (to 35 %) and
//!   the speed drops (to 30 %) in proportion to the clearance left; near the goal the lookahead
//!   is at most half the remaining route (at least 0.3 m);
//!   look-around pauses start as a Poisson process of the style's rate (not within 3 m of the goal
//!   nor 3 s after the last pause);
//! - **pause**: brake to a stop, sweep the heading out by ±A and back (ψ = A sin(2π τ / T) over
//!   the pause duration T), go on;
//! - **braking**: past the stopping point (goal + overshoot, since the driver brakes for a point
//!   beyond the goal), stop;
//! - **back off**: when the safety field stops the robot on the way, 0.6 s of slow motion up the
//!   clearance gradient, then align and go on (near the goal the stop counts as braking);
//! - **dock**: holonomic nudges back to the approach pose, v = k (goal − p) capped at the style's
//!   dock speed, ω = k (ψ* − ψ), until within the style's tolerance and 2.3°, at rest;
//! - **arrived**: at rest. An `arrival` cue fires here; without further navigation cues this is
//!   `nav_contact`.
//!
//! A cue is recorded (and the ground truth switches) when its trigger fires; the operator acts on
//! it after a log-normal reaction delay (rounded to whole odometry periods): replans from where
//! the robot is and drives on. That instant is recorded as a `reaction` event. The route
//! of each leg is the grid planner's ([`crate::planner`], with the style's cost) to the region's
//! pre-approach point, smoothed, then straight to the approach pose.

use serde_json::json;

use crate::base_dynamics::{step, BaseCommand, BaseLimits, BaseState};
use crate::config::{ns, SimConfig};
use crate::error::SimError;
use crate::follower::{pursue, target_speed};
use crate::operator::NavStyle;
use crate::ou_process::OuProcess;
use crate::path::Polyline;
use crate::planner::{plan, PathCost, RouteField};
use crate::pose2::{wrap_angle, Pose2};
use crate::seed::{Draw, TrialSeed};
use crate::task::{ResolvedTask, Trigger};
use crate::trial::{Event, OdomState, TruthChange};
use crate::world::World;

/// Heading error beyond which the operator stops and turns on the spot (rad).
const ALIGN_ENTER: f64 = 70.0 * std::f64::consts::PI / 180.0;
/// Heading error below which the operator drives on after turning (rad).
const ALIGN_EXIT: f64 = 15.0 * std::f64::consts::PI / 180.0;
/// Yaw error accepted at the final alignment (rad).
const DOCK_YAW_TOLERANCE: f64 = 0.04;
/// Speed below which the base counts as at rest (m/s).
const REST_SPEED: f64 = 0.003;
/// Path vertices kept from the planner's cells (every n-th) before smoothing.
const PATH_DECIMATION: usize = 4;
/// Replans allowed after the safety field blocked the robot.
const MAX_REPLANS: u32 = 20;

/// What the navigation phase produced.
#[derive(Debug, Clone)]
pub struct NavOutcome {
    /// Odometry from t = 0 up to and including `nav_contact`.
    pub odom: Vec<OdomState>,
    /// Events (`cue`, `reaction`, `arrival`, `nav_contact`).
    pub events: Vec<Event>,
    /// Ground-truth changes (the start instruction and every navigation cue).
    pub truth: Vec<TruthChange>,
    /// Region of the final goal.
    pub region: usize,
    /// Object of the final goal.
    pub object: Option<String>,
    /// Time of `nav_contact` (ns).
    pub contact_ns: i64,
    /// The pose the base rests at.
    pub rest: Pose2,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Wait {
        until: u64,
    },
    Align,
    Cruise,
    Pause {
        sweep_start: Option<u64>,
        ticks: u64,
        amplitude: f64,
    },
    Braking,
    BackOff {
        until: u64,
    },
    Dock,
    Arrived,
}

/// One leg: the route to a region and the pose to stop at.
struct Leg {
    path: Polyline,
    goal: Pose2,
}

fn plan_leg(
    world: &World,
    cost: &PathCost,
    from: [f64; 2],
    region: usize,
) -> Result<Leg, SimError> {
    let reg = &world.regions()[region];
    let pre = world.pre_approach(region);
    let no_path = || SimError::NoPath {
        region: reg.name.clone(),
        from_x: from[0],
        from_y: from[1],
    };
    let cells = plan(world.clearance(), cost, from, pre).ok_or_else(no_path)?;
    let mut pts: Vec<[f64; 2]> = cells
        .iter()
        .enumerate()
        .filter(|(i, _)| i % PATH_DECIMATION == 0)
        .map(|(_, p)| *p)
        .collect();
    if pts.last() != cells.last() {
        pts.push(pre);
    }
    let min_clear = world.spec().robot.radius + 0.5 * world.spec().robot.planner_margin;
    let route = Polyline::new(pts)
        .resampled(0.1)
        .smoothed(world.clearance(), min_clear, 0.5, 60);
    let mut all = route.points().to_vec();
    all.push([reg.approach.x, reg.approach.y]);
    Ok(Leg {
        path: Polyline::new(all).resampled(0.05),
        goal: reg.approach,
    })
}

fn odom(t_ns: i64, s: &BaseState) -> OdomState {
    OdomState {
        t_ns,
        x: s.pose.x,
        y: s.pose.y,
        yaw: s.pose.yaw,
        vx_body: s.vx,
        vy_body: s.vy,
        wz: s.wz,
    }
}

/// Runs the navigation phase of `task` for an operator of style `style`.
pub fn drive(
    world: &World,
    style: &NavStyle,
    task: &ResolvedTask,
    seed: &TrialSeed,
    cfg: &SimConfig,
    participant: u32,
) -> Result<NavOutcome, SimError> {
    let period = cfg.odom_period_ns();
    let dt = period as f64 * 1e-9;
    let ticks = |seconds: f64| (seconds / dt).round().max(0.0) as u64;
    let robot = &world.spec().robot;
    let limits = BaseLimits {
        accel: style.accel,
        decel: style.decel,
        angular_accel: style.angular_accel,
    };
    let mut d_heading = seed.stream("nav.heading_noise");
    let mut d_speed = seed.stream("nav.speed_noise");
    let mut d_pause = seed.stream("nav.pauses");
    let mut d_react = seed.stream("nav.reaction");
    let mut d_over = seed.stream("nav.overshoot");
    let mut d_route = seed.stream("nav.route");
    let mut heading = OuProcess::new(
        style.heading_noise,
        style.heading_noise_tau,
        dt,
        &mut d_heading,
    );
    let mut speed = OuProcess::new(style.speed_noise, style.speed_noise_tau, dt, &mut d_speed);
    let route = RouteField::random(&world.grid().geometry, style.route_noise, &mut d_route);
    let cost = PathCost {
        robot_radius: robot.radius,
        margin: robot.planner_margin,
        clearance_weight: style.clearance_weight,
        preferred_clearance: style.preferred_clearance,
        route: Some(&route),
    };
    let draw_overshoot = |d: &mut Draw| d.lognormal(style.overshoot.max(1e-4), 0.4).min(0.3);
    let fail = |message: String| SimError::Operator {
        participant,
        task: task.name.clone(),
        message,
    };
    let region_name = |i: usize| world.regions()[i].name.clone();

    let mut st = BaseState::at_rest(robot.start);
    let mut region = task.start.region;
    let mut object = task.start.object.clone();
    let mut leg = plan_leg(world, &cost, [st.pose.x, st.pose.y], region)?;
    let mut s = 0.0;
    let mut overshoot = draw_overshoot(&mut d_over);
    let mut mode = Mode::Wait {
        until: ticks(style.start_delay),
    };
    let mut next_cue = 0usize;
    // Cues heard but not yet acted on: (tick of the reaction, cue index, cue time).
    let mut pending: Vec<(u64, usize, i64)> = Vec::new();
    let mut last_pause_end = 0u64;
    let mut blocked_ticks = 0u32;
    let mut replans = 0u32;
    let mut arrival_reported = false;
    let mut entered_ns: Option<i64> = None;
    let mut out_odom = Vec::new();
    let mut events = Vec::new();
    let mut truth = vec![TruthChange {
        t_ns: 0,
        region: region_name(region),
        object: object.clone(),
    }];
    let max_ns = ns(cfg.max_duration);
    let pause_p = 1.0 - (-style.pause_rate / 60.0 * dt).exp();

    let mut k: u64 = 0;
    loop {
        let t_ns = (k as i64).saturating_mul(period);
        if t_ns > max_ns {
            return Err(fail(format!(
                "the operator did not reach region `{}` within {} s",
                region_name(region),
                cfg.max_duration
            )));
        }
        out_odom.push(odom(t_ns, &st));
        let reg_rect = world.regions()[region].rect;
        if entered_ns.is_none()
            && st.pose.x >= reg_rect[0]
            && st.pose.x <= reg_rect[2]
            && st.pose.y >= reg_rect[1]
            && st.pose.y <= reg_rect[3]
        {
            entered_ns = Some(t_ns);
        }

        // Arrival at the current goal.
        let final_goal = next_cue == task.nav_cues.len() && pending.is_empty();
        if mode == Mode::Arrived && !arrival_reported {
            arrival_reported = true;
            let detail = json!({
                "region": region_name(region),
                "x": st.pose.x,
                "y": st.pose.y,
                "yaw": st.pose.yaw,
                "entered_region_t_ns": entered_ns,
            });
            if final_goal {
                events.push(Event {
                    t_ns,
                    name: "nav_contact".into(),
                    detail,
                });
                return Ok(NavOutcome {
                    odom: out_odom,
                    events,
                    truth,
                    region,
                    object,
                    contact_ns: t_ns,
                    rest: st.pose,
                });
            }
            events.push(Event {
                t_ns,
                name: "arrival".into(),
                detail,
            });
        }

        // Cue triggers.
        if let Some(cue) = task.nav_cues.get(next_cue) {
            let remaining = match mode {
                Mode::Arrived | Mode::Dock => 0.0,
                _ => (leg.path.length() - s).max(0.0),
            };
            let fire = match cue.trigger {
                Trigger::Time(at) => t_ns >= at,
                Trigger::DistanceRemaining(v) => remaining <= v,
                Trigger::Arrival => mode == Mode::Arrived,
                Trigger::ReachFraction(_) | Trigger::ReachArrival => false,
            };
            if fire {
                let delay =
                    d_react.lognormal(style.reaction_delay.max(1e-3), style.reaction_spread);
                events.push(Event {
                    t_ns,
                    name: "cue".into(),
                    detail: json!({
                        "cue": cue.name,
                        "region": region_name(cue.goal.region),
                        "object": cue.goal.object,
                        "reaction_delay_s": delay,
                    }),
                });
                truth.push(TruthChange {
                    t_ns,
                    region: region_name(cue.goal.region),
                    object: cue.goal.object.clone(),
                });
                pending.push((k + ticks(delay), next_cue, t_ns));
                next_cue += 1;
            }
        }

        // The operator acts on a cue.
        while let Some(&(due, ci, cue_ns)) = pending.first() {
            if due > k {
                break;
            }
            pending.remove(0);
            let cue = &task.nav_cues[ci];
            region = cue.goal.region;
            object = cue.goal.object.clone();
            events.push(Event::reaction(
                t_ns,
                &cue.name,
                cue_ns,
                &region_name(region),
                object.as_deref(),
            ));
            leg = plan_leg(world, &cost, [st.pose.x, st.pose.y], region)?;
            s = 0.0;
            overshoot = draw_overshoot(&mut d_over);
            mode = Mode::Align;
            arrival_reported = false;
            entered_ns = None;
        }

        // Commands.
        let n_heading = heading.step(&mut d_heading);
        let n_speed = speed.step(&mut d_speed);
        // Near obstacles a driver looks closer ahead (and cuts no corners) and slows down.
        let c = world.clearance().clearance(st.pose.x, st.pose.y);
        let caution = ((c - robot.radius) / (robot.planner_margin + 0.1)).clamp(0.0, 1.0);
        // Closing in on the goal the lookahead shrinks too (half the remaining route, at least
        // 0.3 m), so the final stretch is driven straight at the table.
        let remaining_route = (leg.path.length() - s).max(0.0);
        let lookahead =
            (style.lookahead * (0.35 + 0.65 * caution)).min((0.5 * remaining_route).max(0.3));
        let p = pursue(&leg.path, s, &st.pose, lookahead);
        let mut cmd = BaseCommand::default();
        match mode {
            Mode::Wait { until } => {
                if k >= until {
                    mode = Mode::Align;
                }
            }
            Mode::Arrived => {}
            Mode::Align => {
                s = p.s;
                if p.alpha.abs() < ALIGN_EXIT {
                    mode = Mode::Cruise;
                } else {
                    cmd.wz = (2.0 * p.alpha).clamp(-0.7 * style.turn_rate, 0.7 * style.turn_rate);
                }
            }
            Mode::Cruise => {
                s = p.s;
                if p.alpha.abs() > ALIGN_ENTER {
                    mode = Mode::Align;
                } else if p.remaining + overshoot < 0.01 {
                    mode = Mode::Braking;
                } else {
                    let cruise =
                        style.cruise_speed * (1.0 + n_speed).max(0.3) * (0.3 + 0.7 * caution);
                    let v = target_speed(cruise, &p, style.decel, overshoot);
                    cmd.vx = v;
                    cmd.wz = (v * p.curvature + n_heading).clamp(-style.turn_rate, style.turn_rate);
                    if p.remaining < 0.05 && st.speed() < 0.01 && v < 0.02 {
                        mode = Mode::Braking;
                    }
                    let pause_ok = p.remaining > 3.0
                        && p.s > 1.0
                        && k.saturating_sub(last_pause_end) as f64 * dt > 3.0;
                    if pause_ok && d_pause.chance(pause_p) {
                        let duration = d_pause.lognormal(style.pause_duration, 0.35);
                        let amplitude = style.look_around * d_pause.range(0.6, 1.0);
                        mode = Mode::Pause {
                            sweep_start: None,
                            ticks: ticks(duration).max(1),
                            amplitude,
                        };
                    }
                }
            }
            Mode::Pause {
                sweep_start,
                ticks: n,
                amplitude,
            } => match sweep_start {
                None => {
                    if st.speed() < 0.01 {
                        mode = Mode::Pause {
                            sweep_start: Some(k),
                            ticks: n,
                            amplitude,
                        };
                    }
                }
                Some(k0) => {
                    let tau = (k - k0) as f64 * dt;
                    let big_t = n as f64 * dt;
                    if k - k0 >= n {
                        mode = Mode::Cruise;
                        last_pause_end = k;
                    } else {
                        let w = std::f64::consts::TAU / big_t;
                        // ψ(τ) = A sin(w τ): the rate at the middle of the next period.
                        let rate = amplitude * w * (w * (tau + dt / 2.0)).cos();
                        cmd.wz = rate.clamp(-style.turn_rate, style.turn_rate);
                    }
                }
            },
            Mode::Braking => {
                if st.speed() < 0.005 {
                    mode = Mode::Dock;
                }
            }
            Mode::BackOff { until } => {
                // Move away from the obstacle the safety field stopped us at: up the clearance
                // gradient (central differences over ±5 cm), slowly.
                let h = 0.05;
                let cl = |x: f64, y: f64| world.clearance().clearance(x, y);
                let (x, y) = (st.pose.x, st.pose.y);
                let g = [cl(x + h, y) - cl(x - h, y), cl(x, y + h) - cl(x, y - h)];
                let n = g[0].hypot(g[1]);
                let dir = if n > 1e-9 {
                    st.pose.inverse_apply([x + g[0] / n, y + g[1] / n])
                } else {
                    [-1.0, 0.0]
                };
                cmd.vx = 0.1 * dir[0];
                cmd.vy = 0.1 * dir[1];
                if k >= until {
                    mode = Mode::Align;
                }
            }
            Mode::Dock => {
                let g = leg.goal;
                let e = st.pose.inverse_apply([g.x, g.y]);
                let dist = e[0].hypot(e[1]);
                let yaw_err = wrap_angle(g.yaw - st.pose.yaw);
                if dist <= style.dock_tolerance && yaw_err.abs() <= DOCK_YAW_TOLERANCE {
                    if st.speed() < REST_SPEED && st.wz.abs() < 0.005 {
                        mode = Mode::Arrived;
                        st.vx = 0.0;
                        st.vy = 0.0;
                        st.wz = 0.0;
                    }
                } else {
                    let gain = 1.0;
                    let (mut vx, mut vy) = (gain * e[0], gain * e[1]);
                    let n = vx.hypot(vy);
                    if n > style.dock_speed {
                        vx *= style.dock_speed / n;
                        vy *= style.dock_speed / n;
                    }
                    if dist <= style.dock_tolerance {
                        vx = 0.0;
                        vy = 0.0;
                    }
                    cmd = BaseCommand {
                        vx,
                        vy,
                        wz: (1.5 * yaw_err).clamp(-0.5, 0.5),
                    };
                }
            }
        }

        if mode != Mode::Arrived {
            let (next, blocked) = step(
                &st,
                cmd,
                &limits,
                dt,
                cfg.base_substeps,
                world.clearance(),
                robot.radius,
            );
            st = next;
            if blocked && mode == Mode::Cruise && p.remaining < 1.0 {
                // Stopped by the safety field short of the table: the stop came early.
                mode = Mode::Braking;
            } else if blocked && matches!(mode, Mode::Cruise | Mode::Align | Mode::BackOff { .. }) {
                if mode == Mode::Cruise {
                    mode = Mode::BackOff {
                        until: k + ticks(0.6),
                    };
                }
                blocked_ticks += 1;
                if blocked_ticks as f64 * dt > 4.0 {
                    replans += 1;
                    if replans > MAX_REPLANS {
                        return Err(fail(format!(
                            "the robot got stuck at ({:.2}, {:.2}) on the way to region `{}`",
                            st.pose.x,
                            st.pose.y,
                            region_name(region)
                        )));
                    }
                    leg = plan_leg(world, &cost, [st.pose.x, st.pose.y], region)?;
                    s = 0.0;
                    mode = Mode::Align;
                    blocked_ticks = 0;
                }
            } else {
                blocked_ticks = 0;
            }
        }
        k += 1;
    }
}
