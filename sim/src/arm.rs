//! The manipulation phase of a simulated operator (paper §"Experimental Tasks": after the scan
//! the operator moves the end effector to the object and commands the grasp; §"Manipulation
//! Phase: Final Refinement via End-effector Motion" reads this TCP stream): reaches built from
//! minimum-jerk sub-movements ([`crate::min_jerk`]) and hesitations, sampled at the TCP rate from
//! `scan_end` (teleoperation resumes) on. The base stands still. With `robot.arm_mode =
//! "cartesian"` (the default, the paper's setup: "the manipulator accepted Cartesian end-effector
//! targets") the TCP is exactly the sum of the sub-movements' minimum-jerk profiles; with
//! `"hand"` the operator's tremor ([`crate::tremor`]) is added to it.
//!
//! One reach to an object (positions in base_link):
//! 1. hesitation: a log-normal pause (median `arm.hesitation`);
//! 2. primary sub-movement from the rest position towards the pre-grasp point (above the grasp
//!    point, `arm.approach_height` above the object's top), falling short by a fraction u ~ N(ū, ū/3) clipped to
//!    [0, 0.5] and scattered by N(0, `arm.endpoint_noise`) per axis; duration |Δ| / `arm.speed`
//!    in [0.6, 4] s; with probability `arm.hesitation_split` it stops part way (45-70 %) for a
//!    short hesitation and then completes;
//! 3. correction sub-movement to the pre-grasp point (residual N(0, 2 mm)), starting at 85 % of
//!    the primary's duration (overlapping it), duration 0.35 s + 4 s/m · |Δ| in [0.35, 1.2] s;
//! 4. dwell (median `arm.dwell`), then a slow descent to the grasp point (or, for an object too
//!    wide for the jaws, to 3 cm above its top: the operator tries and cannot close the gripper),
//!    with a final error N(0, `arm.final_error`) per axis clipped at 2 σ (and at 14 mm in norm);
//!    duration |Δ| /
//!    (0.35 `arm.speed`) in [0.8, 2.5] s;
//! 5. `grasp_command` 0.3 s after the descent ends, unless a cue follows.
//!
//! A `reach_fraction` cue during a reach: after the reaction delay, sub-movements not yet begun
//! are dropped and a new one from where the remaining ones lead to the new pre-grasp point is
//! superimposed (Flash & Henis 1991), followed by a correction. A `reach_arrival` cue fires after
//! the try (median `arm.attempt_time` at the object); after the reaction delay the TCP lifts by the
//! approach height and reaches for the new object.
//!
//! Every cue gives two events: `cue` at the cue (where the ground truth switches) and `reaction`
//! at t_cue + ns(delay), the instant the new sub-movement (or the lift) starts, with the cue's
//! time (`cue_ns`) and the new intended `region` and `object`.
//!
//! Orientation: the tool's z axis points down and the gripper is turned about the vertical
//! towards the reach direction, q = R_z(ψ) R_x(π), ψ = atan2(y − y_s, x − x_s) from the shoulder.

use nalgebra::UnitQuaternion;
use serde_json::json;

use crate::config::ns;
use crate::error::SimError;
use crate::min_jerk::{destination, position, SubMovement};
use crate::operator::Style;
use crate::pose2::Pose2;
use crate::seed::{Draw, TrialSeed};
use crate::task::{Cue, Trigger};
use crate::tremor::Tremor;
use crate::trial::{Event, TcpState, TruthChange};
use crate::truth::object_geometry;
use crate::world::{ArmMode, World};

/// Height above an infeasible object's top where the try ends (m).
const TRY_ABOVE_TOP: f64 = 0.03;
/// Time from the end of the final descent to the grasp command (s).
const GRASP_SETTLE: f64 = 0.3;
/// Largest final position error (m): even with hand tremor (≤ 1.3 · 3 · √(2/3) · 1 mm per
/// axis) the TCP always ends within 2 cm of the grasp point.
const MAX_FINAL_ERROR: f64 = 0.014;
/// Standard deviation of the correction's residual per axis (m).
const CORRECTION_RESIDUAL: f64 = 0.002;

/// What the manipulation phase needs.
#[derive(Debug, Clone, Copy)]
pub struct ArmSetup<'a> {
    /// The world.
    pub world: &'a World,
    /// The goal region (index).
    pub region: usize,
    /// Where the base stands.
    pub rest: Pose2,
    /// The operator.
    pub style: &'a Style,
    /// The object intended when teleoperation resumes.
    pub first_object: &'a str,
    /// Manipulation cues.
    pub cues: &'a [Cue],
    /// `scan_end` (ns): the first TCP sample.
    pub start_ns: i64,
    /// TCP period (ns).
    pub period_ns: i64,
    /// Time recorded after the grasp command (ns).
    pub tail_ns: i64,
}

/// What the manipulation phase produced.
#[derive(Debug, Clone)]
pub struct ArmOutcome {
    /// TCP samples from `start_ns` to `end_ns`.
    pub tcp: Vec<TcpState>,
    /// `cue`, `reaction` and `grasp_command` events (in the order they were made; the trial
    /// sorts them by time).
    pub events: Vec<Event>,
    /// Ground-truth changes at the manipulation cues.
    pub truth: Vec<TruthChange>,
    /// The grasped object.
    pub object: String,
    /// Time of the grasp command (ns).
    pub grasp_ns: i64,
    /// End of the trial (ns).
    pub end_ns: i64,
}

/// A reach in progress: its start and planned arrival above the object.
#[derive(Debug, Clone, Copy)]
struct Reach {
    start: i64,
    end: i64,
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn scale(a: [f64; 3], k: f64) -> [f64; 3] {
    a.map(|x| x * k)
}
fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}
fn noise3(d: &mut Draw, sigma: f64) -> [f64; 3] {
    [sigma * d.normal(), sigma * d.normal(), sigma * d.normal()]
}

/// Points of one object in base_link.
struct Targets {
    grasp: [f64; 3],
    pre: [f64; 3],
    touch: [f64; 3],
}

fn targets(s: &ArmSetup, name: &str) -> Result<Targets, SimError> {
    let g = object_geometry(s.world, s.region, name).ok_or_else(|| SimError::Operator {
        participant: 0,
        task: String::new(),
        message: format!("no object `{name}` in region {}", s.region),
    })?;
    let xy = s.rest.inverse_apply([g.grasp_point[0], g.grasp_point[1]]);
    let grasp = [xy[0], xy[1], g.grasp_point[2]];
    // Above the object's top, whatever its grasp point's height.
    let pre = [
        grasp[0],
        grasp[1],
        grasp[2].max(g.top) + s.style.arm.approach_height,
    ];
    let touch = if g.feasible {
        grasp
    } else {
        [grasp[0], grasp[1], g.top + TRY_ABOVE_TOP]
    };
    Ok(Targets { grasp, pre, touch })
}

/// Plans a primary reach (with its correction) from `from` starting at `t0` to `pre`.
fn primary(
    moves: &mut Vec<SubMovement>,
    s: &ArmSetup,
    d: &mut Draw,
    from: [f64; 3],
    t0: i64,
    pre: [f64; 3],
) -> Reach {
    let a = &s.style.arm;
    let delta = sub(pre, from);
    let u = (a.undershoot + a.undershoot / 3.0 * d.normal()).clamp(0.0, 0.5);
    let end = add(
        add(from, scale(delta, 1.0 - u)),
        noise3(d, a.endpoint_noise),
    );
    let dur = (norm(delta) / a.speed).clamp(0.6, 4.0);
    let split = d.chance(a.hesitation_split);
    let phi = d.range(0.45, 0.7);
    let pause = d.lognormal(0.5 * a.hesitation.max(0.2), 0.4);
    let (prim_end, last) = if split {
        let mid = add(from, scale(sub(end, from), phi));
        let (da, db) = ((dur * phi).max(0.4), (dur * (1.0 - phi)).max(0.4));
        moves.push(SubMovement {
            t0_ns: t0,
            duration_ns: ns(da),
            delta: sub(mid, from),
        });
        let t1 = t0 + ns(da + pause);
        moves.push(SubMovement {
            t0_ns: t1,
            duration_ns: ns(db),
            delta: sub(end, mid),
        });
        (t1 + ns(db), db)
    } else {
        moves.push(SubMovement {
            t0_ns: t0,
            duration_ns: ns(dur),
            delta: sub(end, from),
        });
        (t0 + ns(dur), dur)
    };
    let end_c = correction(moves, d, end, pre, prim_end - ns(0.15 * last));
    Reach {
        start: t0,
        end: end_c,
    }
}

/// A correction from `from` to `pre` (with residual) starting at `t0`; returns its end.
fn correction(
    moves: &mut Vec<SubMovement>,
    d: &mut Draw,
    from: [f64; 3],
    pre: [f64; 3],
    t0: i64,
) -> i64 {
    let target = add(pre, noise3(d, CORRECTION_RESIDUAL));
    let delta = sub(target, from);
    let dur = (0.35 + 4.0 * norm(delta)).clamp(0.35, 1.2);
    moves.push(SubMovement {
        t0_ns: t0,
        duration_ns: ns(dur),
        delta,
    });
    t0 + ns(dur)
}

/// Runs the manipulation phase.
pub fn manipulate(s: &ArmSetup, seed: &TrialSeed) -> Result<ArmOutcome, SimError> {
    let a = &s.style.arm;
    let nav = &s.style.nav;
    let robot = &s.world.spec().robot;
    let home = robot.tcp_home;
    let mut d = seed.stream("arm.reach");
    let mut d_react = seed.stream("arm.reaction");
    let tremor = Tremor::new(
        a.tremor_rms,
        a.tremor_frequency,
        &mut seed.stream("arm.tremor"),
    );
    let region_name = s.world.regions()[s.region].name.clone();
    let period = s.period_ns.max(1);
    // The first TCP sample at or after t.
    let on_grid = |t: i64| {
        let k = (t - s.start_ns).max(0);
        s.start_ns + (k + period - 1) / period * period
    };

    let mut moves: Vec<SubMovement> = Vec::new();
    let mut events = Vec::new();
    let mut truth = Vec::new();
    let mut object = s.first_object.to_string();
    let mut cue_i = 0usize;
    let t0 = s.start_ns + ns(d.lognormal(a.hesitation.max(1e-3), 0.4));
    let mut reach = primary(&mut moves, s, &mut d, home, t0, targets(s, &object)?.pre);
    // A cue at `t` answered at `t_react`: the `cue` event and the truth change at the cue, the
    // `reaction` event when the operator starts acting on it.
    let record = |events: &mut Vec<Event>,
                  truth: &mut Vec<TruthChange>,
                  cue: &Cue,
                  t: i64,
                  t_react: i64,
                  delay: f64| {
        events.push(Event {
            t_ns: t,
            name: "cue".into(),
            detail: json!({
                "cue": cue.name,
                "region": region_name,
                "object": cue.goal.object,
                "reaction_delay_s": delay,
            }),
        });
        events.push(Event::reaction(
            t_react,
            &cue.name,
            t,
            &region_name,
            cue.goal.object.as_deref(),
        ));
        truth.push(TruthChange {
            t_ns: t,
            region: region_name.clone(),
            object: cue.goal.object.clone(),
        });
    };
    let grasp_ns = loop {
        if let Some(cue) = s.cues.get(cue_i) {
            if let Trigger::ReachFraction(f) = cue.trigger {
                let t_cue =
                    on_grid(reach.start + ((reach.end - reach.start) as f64 * f).round() as i64);
                let delay = d_react.lognormal(nav.reaction_delay.max(1e-3), nav.reaction_spread);
                let t_react = t_cue + ns(delay);
                record(&mut events, &mut truth, cue, t_cue, t_react, delay);
                cue_i += 1;
                object = cue.goal.object.clone().unwrap_or(object);
                moves.retain(|m| m.t0_ns < t_react);
                let intended = destination(home, &moves);
                let pre = targets(s, &object)?.pre;
                let delta = sub(add(pre, noise3(&mut d, 0.5 * a.endpoint_noise)), intended);
                let dur = (norm(delta) / a.speed).clamp(0.5, 3.0);
                moves.push(SubMovement {
                    t0_ns: t_react,
                    duration_ns: ns(dur),
                    delta,
                });
                let end_c = correction(
                    &mut moves,
                    &mut d,
                    add(intended, delta),
                    pre,
                    t_react + ns(0.85 * dur),
                );
                reach = Reach {
                    start: t_react,
                    end: end_c,
                };
                continue;
            }
        }
        // Dwell above the object, then the descent.
        let tg = targets(s, &object)?;
        let t_desc = reach
            .end
            .max(moves.iter().map(|m| m.end_ns()).max().unwrap_or(0))
            + ns(d.lognormal(a.dwell.max(1e-3), 0.4));
        let intended = destination(home, &moves);
        let err = noise3(&mut d, a.final_error)
            .map(|e| e.clamp(-2.0 * a.final_error, 2.0 * a.final_error));
        let en = norm(err);
        let err = if en > MAX_FINAL_ERROR {
            scale(err, MAX_FINAL_ERROR / en)
        } else {
            err
        };
        let delta = sub(add(tg.touch, err), intended);
        let dur = (norm(delta) / (0.35 * a.speed)).clamp(0.8, 2.5);
        moves.push(SubMovement {
            t0_ns: t_desc,
            duration_ns: ns(dur),
            delta,
        });
        let arrive = t_desc + ns(dur);
        if let Some(cue) = s.cues.get(cue_i) {
            if cue.trigger == Trigger::ReachArrival {
                let t_cue = on_grid(arrive + ns(d.lognormal(a.attempt_time.max(1e-3), 0.3)));
                let delay = d_react.lognormal(nav.reaction_delay.max(1e-3), nav.reaction_spread);
                let t_react = t_cue + ns(delay);
                record(&mut events, &mut truth, cue, t_cue, t_react, delay);
                cue_i += 1;
                object = cue.goal.object.clone().unwrap_or(object);
                moves.push(SubMovement {
                    t0_ns: t_react,
                    duration_ns: ns(0.8),
                    delta: [0.0, 0.0, a.approach_height],
                });
                let from = destination(home, &moves);
                let pre = targets(s, &object)?.pre;
                reach = primary(&mut moves, s, &mut d, from, t_react + ns(0.5), pre);
                continue;
            }
        }
        break on_grid(arrive + ns(GRASP_SETTLE));
    };
    let tg = targets(s, &object)?;
    events.push(Event {
        t_ns: grasp_ns,
        name: "grasp_command".into(),
        detail: json!({
            "object": object,
            "region": s.world.regions()[s.region].name,
            "grasp_point_base": tg.grasp,
        }),
    });
    let end_ns = grasp_ns + s.tail_ns.max(0);
    let shoulder = robot.arm_shoulder;
    let hand = robot.arm_mode == ArmMode::Hand;
    let n = ((end_ns - s.start_ns) / period) as usize + 1;
    let mut tcp = Vec::with_capacity(n);
    for j in 0..n {
        let t = s.start_ns + j as i64 * period;
        let commanded = position(home, &moves, t);
        let p = if hand {
            add(commanded, tremor.at((t - s.start_ns) as f64 * 1e-9))
        } else {
            commanded
        };
        let xy = s.rest.apply([p[0], p[1]]);
        let psi = (p[1] - shoulder[1]).atan2(p[0] - shoulder[0]);
        let q = UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, psi);
        let c = q.quaternion().coords;
        tcp.push(TcpState {
            t_ns: t,
            p_map: [xy[0], xy[1], p[2]],
            p_base: p,
            q_base: [c[0], c[1], c[2], c[3]],
        });
    }
    Ok(ArmOutcome {
        tcp,
        events,
        truth,
        object,
        grasp_ns,
        end_ns,
    })
}
