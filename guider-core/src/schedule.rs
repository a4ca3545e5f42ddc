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
//! Each stage reads only its inputs' outputs (all earlier in the execution order) and writes only
//! its own, so the result of a tick does not depend on how the firing stages are interleaved: the
//! same inputs and config give the same bits whatever the machine's thread count.
//!
//! # Concurrent snapshot ticks
//!
//! A tick at which an RGB-D snapshot arrived fires the image stages, each milliseconds of work,
//! and many of them are independent (in the built-in config the saliency cue needs neither the
//! plane nor the clusters, and the feasibility checks need only the instance masks). On such a
//! tick, with more than one rayon thread, the firing stages run as a task graph: a stage starts
//! as soon as every firing stage it reads from has finished (rayon's pool; stages that use rayon
//! inside share it). Every other tick runs the stages one after another in execution order,
//! since a thread hand-off costs more than a microsecond-sized stage. Either way the outputs are
//! the same bits; when stages fail, the error reported is the one of the earliest failing stage
//! in execution order (stages that read from a failed stage are not fired).

use crate::belief::Output;
use crate::config::{EventKind, Plan, PlannedStage};
use crate::error::{RunError, StageError};
use crate::grid::MapContext;
use crate::observation::{ObjectSpec, Observations, Streams, TcpSample};
use crate::plugin::{Handle, Inputs, SetupContext, TickContext};

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, RwLock};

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
    /// The goals handed to the stages at setup (the plan's unless replaced).
    goals: Vec<crate::region::Region>,
    /// The provenance handed to the stages at setup.
    provenance: std::collections::BTreeMap<String, String>,
    /// Per stage: (calls, total wall time), kept only when profiling is on.
    profile: Option<Vec<(u64, std::time::Duration)>>,
    /// Per stage: every stage its inputs may be built from (its ancestors, sorted).
    ancestors: Vec<Vec<usize>>,
    /// Per stage: the stages it is an ancestor of (sorted).
    descendants: Vec<Vec<usize>>,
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
        let deps: Vec<Vec<usize>> = plan
            .stages
            .iter()
            .map(|s| {
                let mut d: Vec<usize> = s
                    .inputs
                    .iter()
                    .flat_map(|(_, f)| f.iter().copied())
                    .collect();
                d.sort_unstable();
                d.dedup();
                d
            })
            .collect();
        // Inputs are always earlier in the execution order, so one forward pass closes the sets.
        let mut ancestors: Vec<Vec<usize>> = Vec::with_capacity(n);
        for d in &deps {
            let mut a: Vec<usize> = d.clone();
            for &j in d {
                a.extend_from_slice(&ancestors[j]);
            }
            a.sort_unstable();
            a.dedup();
            ancestors.push(a);
        }
        let mut descendants = vec![Vec::new(); n];
        for (i, a) in ancestors.iter().enumerate() {
            for &j in a {
                descendants[j].push(i);
            }
        }
        Self {
            regions: plan.regions.clone(),
            // Without `[readout] goals` the predictors rank the readout regions.
            goals: if plan.goals.is_empty() {
                plan.regions.clone()
            } else {
                plan.goals.clone()
            },
            provenance: std::collections::BTreeMap::new(),
            plan,
            fired: vec![false; n],
            profile: None,
            ancestors,
            descendants,
        }
    }

    /// Replaces the regions the stages receive at setup (e.g. those a recording's labels name,
    /// when the config has none).
    pub fn set_regions(&mut self, regions: Vec<crate::region::Region>) {
        self.regions = regions;
    }

    /// Replaces the goals the compared predictors receive at setup (e.g. a recording's regions,
    /// when the config names no `[readout] goals`).
    pub fn set_goals(&mut self, goals: Vec<crate::region::Region>) {
        self.goals = goals;
    }

    /// Sets where the observations come from (see [`SetupContext::provenance`]).
    ///
    /// [`SetupContext::provenance`]: crate::SetupContext::provenance
    pub fn set_provenance(&mut self, provenance: std::collections::BTreeMap<String, String>) {
        self.provenance = provenance;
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
        handle(self.plan.stages.as_slice(), i)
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
            goals: &self.goals,
            provenance: &self.provenance,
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
            // 3. stages, in execution order (or as a task graph on snapshot ticks)
            let mut firing = 0;
            for i in 0..self.plan.stages.len() {
                self.fired[i] = ev_fired[self.plan.stages[i].trigger];
                firing += usize::from(self.fired[i]);
            }
            if obs.snapshot_new && firing > 1 && rayon::current_num_threads() > 1 {
                self.fire_concurrently(&obs, k, t, dt).map_err(E::from)?;
            } else {
                for i in 0..self.plan.stages.len() {
                    if !self.fired[i] {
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

impl Pipeline {
    /// Fires the stages marked in `self.fired` as a task graph on rayon's pool: a stage is
    /// spawned once every firing stage among its ancestors has finished without error (not only
    /// its direct inputs: a deferred input that did not fire is a view over stages that may
    /// have). Each stage sits
    /// behind a lock that only its own task takes for writing; its readers are its descendants,
    /// which start after it finished, so no task ever waits for a lock.
    fn fire_concurrently(
        &mut self,
        obs: &Observations,
        tick: u64,
        t_ns: i64,
        dt_ns: i64,
    ) -> Result<(), RunError> {
        let n = self.plan.stages.len();
        let fired = &self.fired;
        let (ancestors, descendants) = (&self.ancestors, &self.descendants);
        let cells: Vec<RwLock<&mut PlannedStage>> =
            self.plan.stages.iter_mut().map(RwLock::new).collect();
        let waiting: Vec<AtomicUsize> = (0..n)
            .map(|i| AtomicUsize::new(ancestors[i].iter().filter(|&&j| fired[j]).count()))
            .collect();
        let results: Vec<Mutex<Option<Fired>>> = (0..n).map(|_| Mutex::new(None)).collect();
        let shared = Graph {
            obs,
            tick,
            t_ns,
            dt_ns,
            ancestors,
            descendants,
            fired,
            cells: &cells,
            waiting: &waiting,
            results: &results,
        };
        rayon::scope(|scope| {
            for i in 0..n {
                if fired[i] && waiting[i].load(Ordering::Acquire) == 0 {
                    let g = &shared;
                    scope.spawn(move |scope| g.run(scope, i));
                }
            }
        });
        drop(cells);
        let mut first_error = None;
        for (i, r) in results.into_iter().enumerate() {
            let r = r.into_inner().unwrap_or_else(|p| p.into_inner());
            let Some((result, took)) = r else { continue };
            if let Some(p) = self.profile.as_mut() {
                p[i].0 += 1;
                p[i].1 += took;
            }
            if let (Err(mut e), None) = (result, &first_error) {
                e.stage = self.plan.stages[i].name.clone();
                first_error = Some(RunError::Stage(e));
            }
        }
        first_error.map_or(Ok(()), Err)
    }
}

/// How one firing ended, and how long it took.
type Fired = (Result<(), StageError>, std::time::Duration);

/// What the tasks of one concurrent tick share.
struct Graph<'p, 's> {
    obs: &'p Observations,
    tick: u64,
    t_ns: i64,
    dt_ns: i64,
    ancestors: &'p [Vec<usize>],
    descendants: &'p [Vec<usize>],
    fired: &'p [bool],
    cells: &'p [RwLock<&'s mut PlannedStage>],
    waiting: &'p [AtomicUsize],
    results: &'p [Mutex<Option<Fired>>],
}

impl<'p> Graph<'p, '_> {
    /// Fires stage `i`, then spawns every firing descendant whose last firing ancestor this was.
    fn run<'scope>(&'p self, scope: &rayon::Scope<'scope>, i: usize)
    where
        'p: 'scope,
    {
        let started = std::time::Instant::now();
        let result = {
            let guards: Vec<_> = self.ancestors[i]
                .iter()
                .map(|&j| (j, self.cells[j].read().unwrap_or_else(|p| p.into_inner())))
                .collect();
            let mut view: Vec<Option<&PlannedStage>> = vec![None; self.cells.len()];
            for (j, g) in &guards {
                view[*j] = Some(&***g);
            }
            let view = Sparse(view);
            let mut guard = self.cells[i].write().unwrap_or_else(|p| p.into_inner());
            // The stage's own wiring is read while its state is written: disjoint fields.
            let me: &mut PlannedStage = &mut guard;
            let inputs = inputs_of(&view, &me.inputs);
            let ctx = TickContext {
                tick: self.tick,
                t_ns: self.t_ns,
                dt_ns: self.dt_ns,
                obs: self.obs,
                inputs: &inputs,
            };
            me.stage.fire(&ctx)
        };
        let ok = result.is_ok();
        *self.results[i].lock().unwrap_or_else(|p| p.into_inner()) =
            Some((result, started.elapsed()));
        if !ok {
            return;
        }
        for &d in &self.descendants[i] {
            if self.fired[d] && self.waiting[d].fetch_sub(1, Ordering::AcqRel) == 1 {
                scope.spawn(move |scope| self.run(scope, d));
            }
        }
    }
}

/// Access to the stages by execution-order index: a whole slice, or the locked subset a
/// concurrent task reads.
trait Stages {
    /// Stage `i`; only asked for stages the caller may read.
    fn at(&self, i: usize) -> &PlannedStage;
}

impl Stages for [PlannedStage] {
    fn at(&self, i: usize) -> &PlannedStage {
        &self[i]
    }
}

/// The stages a concurrent task holds read locks on (`None` elsewhere).
struct Sparse<'g>(Vec<Option<&'g PlannedStage>>);

impl Stages for Sparse<'_> {
    fn at(&self, i: usize) -> &PlannedStage {
        // Every stage an input is built from is among the task's ancestors, all locked.
        self.0[i].expect("a stage's inputs are among its ancestors")
    }
}

/// The inputs of a stage wired to `wiring`, all of them earlier in `stages`.
fn inputs_of<'a, S: Stages + ?Sized>(
    stages: &'a S,
    wiring: &[(&'static str, Vec<usize>)],
) -> Inputs<'a> {
    Inputs {
        ports: wiring
            .iter()
            .map(|(port, from)| (*port, from.iter().map(|&j| handle(stages, j)).collect()))
            .collect(),
    }
}

/// The output of stage `i`, building its view over its own inputs when it is deferred.
fn handle<S: Stages + ?Sized>(stages: &S, i: usize) -> Handle<'_> {
    let s = stages.at(i);
    match s.stage.output() {
        Output::Deferred => {
            let inputs = inputs_of(stages, &s.inputs);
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
    use crate::belief::Kinematics;
    use crate::belief::PortKind;
    use crate::config::load_config_str;
    use crate::error::ParamError;
    use crate::observation::Streams;
    use crate::perception::Snapshot;
    use crate::plugin::{Cue, PluginSpec, PortSpec, Stage};
    use crate::registry::Registry;
    use crate::vision::{DepthImage, Intrinsics, RgbImage};
    use crate::ParamSpec;
    use std::sync::Arc;

    /// `q[0] = add + 10 · Σ q[0] of the inputs`, after `sleep_ms` (so that independent stages
    /// overlap); fails at every firing when `fail` is set.
    struct Chain {
        add: f64,
        fail: bool,
        sleep_ms: u64,
        out: Kinematics,
    }

    impl Cue for Chain {
        fn evaluate(&mut self, ctx: &TickContext<'_>) -> Result<(), StageError> {
            std::thread::sleep(std::time::Duration::from_millis(self.sleep_ms));
            if self.fail {
                return Err(StageError::msg("told to fail"));
            }
            let mut sum = 0.0;
            for h in ctx.inputs.ports.iter().flat_map(|(_, v)| v) {
                if let Output::Kinematics(k) = h.output() {
                    sum += k.q[0];
                }
            }
            self.out.q[0] = self.add + 10.0 * sum;
            Ok(())
        }
        fn evidence(&self) -> Output<'_> {
            Output::Kinematics(&self.out)
        }
    }

    fn build(t: &toml::Table) -> Result<Stage, ParamError> {
        let f = |k: &str| t.get(k).and_then(|v| v.as_float()).unwrap_or(0.0);
        Ok(Stage::Cue(Box::new(Chain {
            add: f("add"),
            fail: t.get("fail").and_then(|v| v.as_bool()).unwrap_or(false),
            sleep_ms: t.get("sleep_ms").and_then(|v| v.as_integer()).unwrap_or(0) as u64,
            out: Kinematics::default(),
        })))
    }

    static CHAIN: PluginSpec = PluginSpec {
        name: "test.chain",
        description: "test cue",
        paper: "-",
        params: &[
            ParamSpec {
                key: "add",
                symbol: "-",
                unit: "1",
                default: "0.0",
                range: "any",
                doc: "added",
            },
            ParamSpec {
                key: "fail",
                symbol: "-",
                unit: "1",
                default: "false",
                range: "bool",
                doc: "fail",
            },
            ParamSpec {
                key: "sleep_ms",
                symbol: "-",
                unit: "ms",
                default: "0",
                range: "[0, inf)",
                doc: "sleep",
            },
        ],
        inputs: &[PortSpec {
            name: "from",
            kind: PortKind::Kinematics,
            many: true,
            doc: "upstream",
        }],
        output: PortKind::Kinematics,
        build,
        module: module_path!(),
    };

    /// A diamond a → (b, c) → d plus an independent e, all on the snapshot event, the stages
    /// named in `fail` failing; each stage's q[0] after one snapshot tick on `threads` threads,
    /// with the number of times each fired.
    fn run_diamond(fail: &[&str], threads: usize) -> Result<Vec<(String, f64, u64)>, RunError> {
        let (result, stages) = run_diamond_state(fail, threads)?;
        result.map(|_| stages)
    }

    /// [`run_diamond`]'s run result and the stages' state (q[0], firings) whatever the result.
    #[allow(clippy::type_complexity)]
    fn run_diamond_state(
        fail: &[&str],
        threads: usize,
    ) -> Result<(Result<u64, RunError>, Vec<(String, f64, u64)>), RunError> {
        let reg = Registry::from_specs([&CHAIN]).unwrap();
        let stages = [
            ("a", 1.0, 5, "[]"),
            ("b", 2.0, 20, "[\"a\"]"),
            ("c", 3.0, 0, "[\"a\"]"),
            ("d", 4.0, 0, "[\"b\", \"c\"]"),
            ("e", 5.0, 10, "[]"),
        ];
        let mut text = String::from("[scheduler]\ndt = 0.004\n");
        for (name, add, sleep, from) in stages {
            text += &format!(
                "[stages.{name}]\nkind = \"test.chain\"\ntrigger = \"snapshot\"\nadd = {add:?}\n\
                 sleep_ms = {sleep}\nfail = {}\n",
                fail.contains(&name)
            );
            text += &format!("inputs = {{ from = {from} }}\n");
        }
        let plan = load_config_str(&text, std::path::Path::new("diamond.toml"), &reg)
            .map_err(|e| RunError::Input(e.to_string()))?;
        let snap = Arc::new(Snapshot {
            t_ns: 0,
            rgb: RgbImage {
                width: 1,
                height: 1,
                data: vec![[0; 3]],
            },
            depth: DepthImage {
                width: 1,
                height: 1,
                mm: vec![0],
            },
            intrinsics: Intrinsics {
                width: 1,
                height: 1,
                fx: 1.0,
                fy: 1.0,
                cx: 0.5,
                cy: 0.5,
            },
            pose: crate::vision::Pose::identity(),
        });
        let streams = Streams::new(Vec::new(), Vec::new())
            .and_then(|s| s.with_snapshots(vec![snap]))
            .map_err(RunError::Input)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut p = Pipeline::new(plan);
        p.set_profiling(true);
        let result = pool.install(|| p.run(&streams, |_, _| Ok::<(), RunError>(())));
        let times = p.stage_times();
        let stages = (0..p.plan().stages.len())
            .map(|i| {
                let q = match p.handle(i).output() {
                    Output::Kinematics(k) => k.q[0],
                    _ => f64::NAN,
                };
                (p.plan().stages[i].name.clone(), q, times[i].calls)
            })
            .collect();
        Ok((result, stages))
    }

    #[test]
    fn a_snapshot_tick_gives_the_sequential_values_on_any_thread_count() {
        // By hand: a = 1, b = 2 + 10·1, c = 3 + 10·1, d = 4 + 10·(12 + 13) = 254, e = 5.
        let expect: Vec<(String, f64, u64)> = [
            ("a", 1.0),
            ("b", 12.0),
            ("c", 13.0),
            ("d", 254.0),
            ("e", 5.0),
        ]
        .iter()
        .map(|(n, q)| (n.to_string(), *q, 1))
        .collect();
        for threads in [1, 2, 4] {
            assert_eq!(
                run_diamond(&[], threads).unwrap(),
                expect,
                "{threads} threads"
            );
        }
    }

    #[test]
    fn the_earliest_failing_stage_is_reported_on_any_thread_count() {
        // b (slow) and e (faster) both fail: b is earlier in execution order, so b is reported
        // whichever ends first, as in the one-after-another run.
        for threads in [1, 2, 4] {
            match run_diamond(&["b", "e"], threads) {
                Err(RunError::Stage(e)) => {
                    assert_eq!((e.stage.as_str(), e.msg.as_str()), ("b", "told to fail"))
                }
                other => panic!("{threads} threads: {other:?}"),
            }
        }
    }

    #[test]
    fn descendants_of_a_failed_stage_do_not_fire() {
        // c fails: d (which reads c) never fires. Run as a task graph, a, b and e still fire
        // (a stage runs once its own ancestors are done); one after another, the run stops at c.
        for (threads, fired) in [
            (1, [1, 1, 1, 0, 0]),
            (2, [1, 1, 1, 0, 1]),
            (4, [1, 1, 1, 0, 1]),
        ] {
            let (result, stages) = run_diamond_state(&["c"], threads).unwrap();
            assert!(
                matches!(&result, Err(RunError::Stage(e)) if e.stage == "c"),
                "{threads} threads: {result:?}"
            );
            let calls: Vec<u64> = stages.iter().map(|s| s.2).collect();
            assert_eq!(calls, fired, "{threads} threads");
        }
    }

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
