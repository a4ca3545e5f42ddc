//! Replaying a stage's recorded answer instead of recomputing it: how an ablation shares
//! perception between variants that leave perception untouched (issue 6, item 7).
//!
//! A stage's [`Plan::signature`] describes everything its output depends on besides the
//! observations: its plugin, parameters, trigger and, recursively, the same of every stage
//! upstream of it. Two plans whose object-list stages have equal signatures compute the same
//! object list from the same snapshot, so the second may take the first one's answer:
//! [`Plan::replace_with_recorded`] swaps the stage for one that hands out the recorded lists, one
//! per firing, and drops the stages only it needed.

use crate::belief::{Output, PortKind};
use crate::config::Plan;
use crate::error::{ParamError, StageError};
use crate::perception::Detections;
use crate::plugin::{Cue, PluginSpec, Stage, TickContext};

fn not_configurable(_: &toml::Table) -> Result<Stage, ParamError> {
    Err(ParamError::new(
        "kind",
        "`core.recorded_detections` is made by the program, not by a config",
    ))
}

/// The plugin of a replaced stage (not registered: no config can name it).
pub static RECORDED_DETECTIONS: PluginSpec = PluginSpec {
    name: "core.recorded_detections",
    description: "Hands out object lists recorded from an earlier run, one per firing",
    paper: "-",
    params: &[],
    inputs: &[],
    output: PortKind::Detections,
    build: not_configurable,
    module: module_path!(),
};

/// The recorded object lists, handed out in firing order.
struct RecordedDetections {
    recorded: Vec<Detections>,
    next: usize,
    current: Detections,
}

impl Cue for RecordedDetections {
    fn evaluate(&mut self, _ctx: &TickContext<'_>) -> Result<(), StageError> {
        let d = self.recorded.get(self.next).ok_or_else(|| {
            StageError::msg(format!(
                "fired more often than the recorded run ({} firings)",
                self.recorded.len()
            ))
        })?;
        self.current = d.clone();
        self.next += 1;
        Ok(())
    }
    fn evidence(&self) -> Output<'_> {
        Output::Detections(&self.current)
    }
}

impl Plan {
    /// Everything the output of stage `i` depends on besides the observations, as canonical
    /// text: the tick Δt, then, for the stage and each stage upstream of it in execution order,
    /// its name, plugin, trigger, parameters as resolved and wiring (by stage name). Equal
    /// signatures, equal outputs.
    pub fn signature(&self, i: usize) -> String {
        let mut up = vec![false; self.stages.len()];
        let mut stack = vec![i];
        while let Some(j) = stack.pop() {
            if j < up.len() && !up[j] {
                up[j] = true;
                stack.extend(
                    self.stages[j]
                        .inputs
                        .iter()
                        .flat_map(|(_, f)| f.iter().copied()),
                );
            }
        }
        let mut out = format!("dt_ns={}", self.dt_ns);
        for (j, s) in self.stages.iter().enumerate().filter(|(j, _)| up[*j]) {
            let ev = &self.events[s.trigger];
            out.push_str(&format!(
                "\n{}: {} on {}={:?} {}",
                s.name,
                s.spec.name,
                ev.name,
                ev.kind,
                toml::Value::Table(s.params.clone())
            ));
            for (port, from) in &s.inputs {
                let names: Vec<&str> = from.iter().map(|&k| self.stages[k].name.as_str()).collect();
                out.push_str(&format!(" {port}={names:?}"));
            }
            if j == i {
                out.push_str(" (output)");
            }
        }
        out
    }

    /// The stages a run reads: the readouts (area, region, objects, detections) and compared
    /// methods.
    pub fn readout_stages(&self) -> Vec<usize> {
        let mut r: Vec<usize> = [self.area, self.region, self.objects, self.detections]
            .into_iter()
            .flatten()
            .chain(self.compare.iter().map(|c| c.stage))
            .collect();
        r.sort_unstable();
        r.dedup();
        r
    }

    /// Replaces stage `i`, which must output an object list, by one that hands out `recorded`
    /// (one list per firing of its trigger, in order), and drops every stage that only fed it:
    /// afterwards the plan keeps the readout stages and their upstream.
    pub fn replace_with_recorded(
        &mut self,
        i: usize,
        recorded: Vec<Detections>,
    ) -> Result<(), String> {
        let s = self
            .stages
            .get_mut(i)
            .ok_or_else(|| format!("no stage {i}"))?;
        if s.spec.output != PortKind::Detections {
            return Err(format!(
                "stage `{}` outputs a {}, not an object list",
                s.name,
                s.spec.output.name()
            ));
        }
        s.spec = &RECORDED_DETECTIONS;
        s.inputs.clear();
        s.params = toml::Table::new();
        s.stage = Stage::Cue(Box::new(RecordedDetections {
            recorded,
            next: 0,
            current: Detections::default(),
        }));
        let roots = self.readout_stages();
        self.retain_upstream_of(&roots);
        Ok(())
    }
}
