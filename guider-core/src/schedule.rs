//! The fixed-timestep scheduler.
//!
//! Tick k happens at `t_k = t_0 + k·Δt` (integer nanoseconds, `t_0` the earliest sample of any
//! stream), for every k up to the last sample of any stream. At each tick the scheduler
//! 1. consumes, in time order, every odometry sample with `t <= t_k` (firing `moved` events on the
//!    way: at most once per tick),
//! 2. interpolates the TCP stream linearly to `t_k` (so a 250 Hz stream at Δt = 4 ms gives
//!    exactly its samples),
//! 3. runs, in the execution order fixed at load time, every stage whose event fired.
//!
//! Everything is single-threaded and ordered, so the same inputs and config give the same bits
//! whatever the machine's thread count.

use crate::belief::Output;
use crate::config::{EventKind, Plan, PlannedStage};
use crate::error::{RunError, StageError};
use crate::grid::MapContext;
use crate::observation::{ObjectSpec, Observations, Streams, TcpSample};
use crate::plugin::{Handle, Inputs, SetupContext, TickContext};

/// What happened at one tick, handed to the run's observer.
pub struct TickReport<'a> {
    /// Tick index.
    pub tick: u64,
    /// Tick time (ns).
    pub t_ns: i64,
    /// Per stage (execution order): whether it fired this tick.
    pub fired: &'a [bool],
    /// Observations at this tick.
    pub obs: &'a Observations,
}

/// A built pipeline ready to run.
pub struct Pipeline {
    plan: Plan,
    fired: Vec<bool>,
    /// The regions handed to the stages at setup (the plan's unless replaced).
    regions: Vec<crate::region::Region>,
    /// Per stage: (calls, total wall time), kept only when profiling is on.
    profile: Option<Vec<(u64, std::time::Duration)>>,
}

/// One stage's share of a profiled run (see [`Pipeline::set_profiling`]).
#[derive(Debug, Clone, PartialEq)]
pub struct StageTime {
    /// The stage's name in the config.
    pub name: String,
    /// How many times it fired.
    pub calls: u64,
    /// Total wall time of its `fire` calls.
    pub total: std::time::Duration,
}

impl Pipeline {
    /// Wraps a plan.
    pub fn new(plan: Plan) -> Self {
        let n = plan.stages.len();
        Self {
            regions: plan.regions.clone(),
            plan,
            fired: vec![false; n],
            profile: None,
        }
    }

    /// Replaces the regions the stages receive at setup (e.g. those a recording's labels name,
    /// when the config has none).
    pub fn set_regions(&mut self, regions: Vec<crate::region::Region>) {
        self.regions = regions;
    }

    /// Turns per-stage wall-time measurement on or off (off by default). The times are for
    /// reports and benchmarks only: no stage sees them, so the outputs stay bit-identical.
    pub fn set_profiling(&mut self, on: bool) {
        self.profile = on.then(|| vec![(0, std::time::Duration::ZERO); self.plan.stages.len()]);
    }

    /// Per-stage times since profiling was turned on, in execution order (empty when off).
    pub fn stage_times(&self) -> Vec<StageTime> {
        let Some(p) = &self.profile else {
            return Vec::new();
        };
        self.plan
            .stages
            .iter()
            .zip(p)
            .map(|(s, &(calls, total))| StageTime {
                name: s.name.clone(),
                calls,
                total,
            })
            .collect()
    }

    /// The plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// The output of stage `i` (execution order), views resolved.
    pub fn handle(&self, i: usize) -> Handle<'_> {
        handle(&self.plan.stages, i)
    }

    /// Hands the static context to every stage.
    pub fn setup(
        &mut self,
        map: Option<&MapContext>,
        objects: Option<&[ObjectSpec]>,
    ) -> Result<(), StageError> {
        let ctx = SetupContext {
            map,
            objects,
            regions: &self.regions,
            dt_ns: self.plan.dt_ns,
        };
        for s in &mut self.plan.stages {
            s.stage.setup(&ctx).map_err(|mut e| {
                e.stage = s.name.clone();
                e
            })?;
        }
        Ok(())
    }

    /// Runs over the streams, calling `observe` after every tick.
    pub fn run<E: From<RunError>>(
        &mut self,
        streams: &Streams,
        mut observe: impl FnMut(&TickReport<'_>, &Pipeline) -> Result<(), E>,
    ) -> Result<u64, E> {
        let Some((t0, _)) = streams.span() else {
            return Ok(0);
        };
        let dt = self.plan.dt_ns;
        let n_ticks = streams
            .tick_count(dt)
            .map_err(|m| E::from(RunError::Input(m)))?;
        let odom = streams.odom();
        let tcp = streams.tcp();
        let snaps = streams.snapshots();
        let mut next_snap = 0usize;
        let mut next_odom = 0usize;
        let mut tcp_seg = 0usize;
        let mut obs = Observations::default();
        let mut moved_ref: Vec<Option<[f64; 2]>> = vec![None; self.plan.events.len()];
        let mut ev_fired = vec![false; self.plan.events.len()];
        for k in 0..n_ticks {
            let t = t0 + k as i64 * dt;
            ev_fired.iter_mut().for_each(|f| *f = false);
            // 1. odometry, in time order
            obs.odom_new = false;
            while next_odom < odom.len() && odom[next_odom].t_ns <= t {
                let s = odom[next_odom];
                next_odom += 1;
                obs.odom = Some(s);
                obs.odom_new = true;
                for (e, ev) in self.plan.events.iter().enumerate() {
                    if let EventKind::Moved { distance } = ev.kind {
                        match moved_ref[e] {
                            None => moved_ref[e] = Some([s.x, s.y]),
                            Some([x, y]) => {
                                if ((s.x - x).powi(2) + (s.y - y).powi(2)).sqrt() >= distance {
                                    moved_ref[e] = Some([s.x, s.y]);
                                    ev_fired[e] = true;
                                }
                            }
                        }
                    }
                }
            }
            obs.snapshot_new = false;
            while next_snap < snaps.len() && snaps[next_snap].t_ns <= t {
                obs.snapshot = Some(snaps[next_snap].clone());
                obs.snapshot_new = true;
                next_snap += 1;
            }
            // 2. TCP, linearly interpolated to t
            obs.tcp = interpolate(tcp, &mut tcp_seg, t);
            for (e, ev) in self.plan.events.iter().enumerate() {
                ev_fired[e] |= match ev.kind {
                    EventKind::Tick => true,
                    EventKind::Odom => obs.odom_new,
                    EventKind::Tcp => obs.tcp.is_some(),
                    EventKind::Snapshot => obs.snapshot_new,
                    EventKind::Period { ticks } => k % ticks == 0,
                    EventKind::Moved { .. } => false,
                };
            }
            // 3. stages, in execution order
            for i in 0..self.plan.stages.len() {
                let fire = ev_fired[self.plan.stages[i].trigger];
                self.fired[i] = fire;
                if !fire {
                    continue;
                }
                let (done, rest) = self.plan.stages.split_at_mut(i);
                let me = &mut rest[0];
                let inputs = inputs_of(done, &me.inputs);
                let ctx = TickContext {
                    tick: k,
                    t_ns: t,
                    dt_ns: dt,
                    obs: &obs,
                    inputs: &inputs,
                };
                let started = self.profile.as_ref().map(|_| std::time::Instant::now());
                let result = me.stage.fire(&ctx);
                if let (Some(p), Some(t)) = (self.profile.as_mut(), started) {
                    p[i].0 += 1;
                    p[i].1 += t.elapsed();
                }
                result.map_err(|mut e| {
                    e.stage = me.name.clone();
                    E::from(RunError::Stage(e))
                })?;
            }
            let report = TickReport {
                tick: k,
                t_ns: t,
                fired: &self.fired,
                obs: &obs,
            };
            observe(&report, self)?;
        }
        Ok(n_ticks)
    }
}

/// The inputs of a stage wired to `wiring`, all of them earlier in `stages`.
fn inputs_of<'a>(stages: &'a [PlannedStage], wiring: &[(&'static str, Vec<usize>)]) -> Inputs<'a> {
    Inputs {
        ports: wiring
            .iter()
            .map(|(port, from)| (*port, from.iter().map(|&j| handle(stages, j)).collect()))
            .collect(),
    }
}

/// The output of `stages[i]`, building its view over its own inputs when it is deferred.
fn handle(stages: &[PlannedStage], i: usize) -> Handle<'_> {
    let s = &stages[i];
    match s.stage.output() {
        Output::Deferred => {
            let inputs = inputs_of(&stages[..i], &s.inputs);
            match s.stage.view(inputs) {
                Some(v) => Handle::View(v),
                None => Handle::Out(Output::Deferred),
            }
        }
        o => Handle::Out(o),
    }
}

/// Linear interpolation of the TCP stream at `t`; `seg` is a cursor that only moves forward.
fn interpolate(tcp: &[TcpSample], seg: &mut usize, t: i64) -> Option<TcpSample> {
    let (first, last) = (tcp.first()?, tcp.last()?);
    if t < first.t_ns || t > last.t_ns {
        return None;
    }
    while *seg + 1 < tcp.len() && tcp[*seg + 1].t_ns <= t {
        *seg += 1;
    }
    let a = tcp[*seg];
    if a.t_ns == t || *seg + 1 == tcp.len() {
        return Some(TcpSample { t_ns: t, p: a.p });
    }
    let b = tcp[*seg + 1];
    let w = (t - a.t_ns) as f64 / (b.t_ns - a.t_ns) as f64;
    let p = [0, 1, 2].map(|i| a.p[i] + w * (b.p[i] - a.p[i]));
    Some(TcpSample { t_ns: t, p })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_hits_samples_and_midpoints() {
        let tcp = vec![
            TcpSample {
                t_ns: 0,
                p: [0.0, 0.0, 0.0],
            },
            TcpSample {
                t_ns: 4_000_000,
                p: [1.0, 2.0, 3.0],
            },
            TcpSample {
                t_ns: 8_000_000,
                p: [1.0, 2.0, 5.0],
            },
        ];
        let mut seg = 0;
        assert_eq!(interpolate(&tcp, &mut seg, 0).unwrap().p, [0.0, 0.0, 0.0]);
        assert_eq!(
            interpolate(&tcp, &mut seg, 2_000_000).unwrap().p,
            [0.5, 1.0, 1.5]
        );
        assert_eq!(
            interpolate(&tcp, &mut seg, 4_000_000).unwrap().p,
            [1.0, 2.0, 3.0]
        );
        assert_eq!(
            interpolate(&tcp, &mut seg, 8_000_000).unwrap().p,
            [1.0, 2.0, 5.0]
        );
        assert!(interpolate(&tcp, &mut seg, 8_000_001).is_none());
    }
}
