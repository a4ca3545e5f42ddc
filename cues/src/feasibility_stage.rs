//! The adapter that turns any [`FeasibilityCheck`] into a pipeline stage (paper §"Logical
//! Constraints and Tool Affordances").
//!
//! The stage judges every candidate object (the 8-connected components of the merged instance
//! mask F, see [`crate::candidates`]) with its check, the snapshot's depth and intrinsics, the
//! metric scale γ = Z_obj / f_x and the tool file, and outputs one verdict per object plus the
//! masks the pixel cascade multiplies by (M_bbox, M_morph, M_adv-obj and M_adv-rect). This is the
//! contract a new gripper's or tool's check implements: write a [`FeasibilityCheck`], register it
//! with [`register_check!`](crate::register_check) in its own file, list it in the tool file.

use std::path::Path;

use guider_core::perception::{Feasibility, GraspRect as CoreRect, ObjectVerdict};
use guider_core::vision::Mask;
use guider_core::{Cue, Output, ParamError, ParamSpec, StageError, TickContext};

use crate::tool::{FeasibilityCheck, ObjectView, Tool};

/// The `tool` key every feasibility stage takes besides its own parameters.
pub const TOOL_PARAM: ParamSpec = ParamSpec {
    key: "tool",
    symbol: "-",
    unit: "path",
    default: "\"\"",
    range: "a tool TOML file, or \"\" for the built-in Robotiq 2F-85",
    doc: "tool file (jaw opening 2r, finger thickness w_f, clearance, checks), relative to the config file",
};

/// Splits the `tool` key off a stage table and loads the tool (the built-in Robotiq 2F-85 when
/// absent).
pub fn take_tool(t: &toml::Table) -> Result<(Tool, toml::Table), ParamError> {
    let mut rest = t.clone();
    let tool = match rest.remove("tool") {
        None => Tool::default(),
        Some(toml::Value::String(s)) if s.is_empty() => Tool::default(),
        Some(toml::Value::String(s)) => {
            Tool::load(Path::new(&s)).map_err(|e| ParamError::new("tool", e.to_string()))?
        }
        Some(v) => {
            return Err(ParamError::new(
                "tool",
                format!("expected a path string, found {}", v.type_str()),
            ))
        }
    };
    Ok((tool, rest))
}

/// A feasibility check as a stage.
pub struct FeasibilityStage<C: FeasibilityCheck> {
    check: C,
    tool: Tool,
    out: Feasibility,
}

impl<C: FeasibilityCheck> FeasibilityStage<C> {
    /// A stage running `check` for `tool`.
    pub fn new(check: C, tool: Tool) -> Self {
        let out = Feasibility {
            check: check.name().to_string(),
            verdicts: Vec::new(),
            masks: Vec::new(),
        };
        Self { check, tool, out }
    }
}

impl<C: FeasibilityCheck + 'static> Cue for FeasibilityStage<C> {
    fn evaluate(&mut self, ctx: &TickContext<'_>) -> Result<(), StageError> {
        let ins = ctx.inputs.instances("instances")?;
        let snap = ctx.snapshot()?;
        let (w, h) = (ins.merged.width, ins.merged.height);
        let name = self.check.name().to_string();
        let mut feasible_mask = Mask::empty(w, h);
        let mut rect_mask = Mask::empty(w, h);
        let mut verdicts = Vec::new();
        for obj in crate::candidates::components(&ins.merged) {
            let view = ObjectView::new(&obj, &snap.depth, &snap.intrinsics);
            let v = self.check.check(&view, &self.tool);
            for (m, &f) in feasible_mask.data.iter_mut().zip(&v.mask.data) {
                *m |= f;
            }
            for r in &v.rects {
                r.rasterise_into(&mut rect_mask);
            }
            verdicts.push(ObjectVerdict {
                feasible: v.feasible,
                reason: v.error.as_ref().map(|e| e.to_string()),
                rects: v
                    .rects
                    .iter()
                    .map(|r| CoreRect {
                        centre: r.centre,
                        length: r.length,
                        height: r.height,
                        angle: r.angle,
                    })
                    .collect(),
            });
        }
        let masks = if name == "adv" {
            vec![
                ("adv_obj".to_string(), feasible_mask),
                ("adv_rect".to_string(), rect_mask),
            ]
        } else {
            vec![(name.clone(), feasible_mask)]
        };
        self.out = Feasibility {
            check: name,
            verdicts,
            masks,
        };
        Ok(())
    }
    fn evidence(&self) -> Output<'_> {
        Output::Feasibility(&self.out)
    }
}

/// Registers a feasibility check as a plugin: `register_check!(name, description, paper, params,
/// build)` where `build(&toml::Table) -> Result<impl FeasibilityCheck, ParamError>` gets the
/// stage table without its `tool` key.
#[macro_export]
macro_rules! register_check {
    ($name:literal, $desc:literal, $paper:literal, $params:expr, $build:path) => {
        const _: () = {
            fn build_stage(t: &toml::Table) -> Result<guider_core::Stage, guider_core::ParamError> {
                let (tool, rest) = $crate::feasibility_stage::take_tool(t)?;
                let check = $build(&rest)?;
                Ok(guider_core::Stage::Cue(Box::new($crate::feasibility_stage::FeasibilityStage::new(check, tool))))
            }
            guider_core::inventory::submit! {
                guider_core::PluginSpec {
                    name: $name,
                    description: $desc,
                    paper: $paper,
                    params: $params,
                    inputs: &[guider_core::PortSpec {
                        name: "instances",
                        kind: guider_core::PortKind::Instances,
                        many: false,
                        doc: "instance masks; the candidate objects are the components of their merge F",
                    }],
                    output: guider_core::PortKind::Feasibility,
                    build: build_stage,
                    module: module_path!(),
                }
            }
        };
    };
}
