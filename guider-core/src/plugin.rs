//! The two plugin traits, [`Cue`] and [`BeliefLayer`], and what a plugin registers.
//!
//! A **cue** turns observations (and upstream outputs) into fresh evidence each time it fires: a
//! field over the map, a mask over the image, a factor per object. A **belief layer** holds state
//! that it advances each time it fires, and exposes a belief: a grid or a distribution over
//! objects. Both are built from their TOML table by the constructor their [`PluginSpec`] names.

use crate::belief::{GridBelief, Kinematics, ObjectBelief, Output, PortKind, SparseField};
use crate::error::{ParamError, StageError};
use crate::grid::MapContext;
use crate::observation::{ObjectSpec, Observations};
use crate::params::ParamSpec;

/// What a stage may read once, before the first tick.
#[derive(Clone, Copy)]
pub struct SetupContext<'a> {
    /// The occupancy map and its classification, when the run has one.
    pub map: Option<&'a MapContext>,
    /// The object hypotheses, when the run has them.
    pub objects: Option<&'a [ObjectSpec]>,
    /// The base tick Δt (ns).
    pub dt_ns: i64,
}

impl<'a> SetupContext<'a> {
    /// The map, or an error saying this stage needs one.
    pub fn require_map(&self) -> Result<&'a MapContext, StageError> {
        self.map.ok_or_else(|| StageError::msg("needs an occupancy map (--map)"))
    }
    /// The objects, or an error saying this stage needs them.
    pub fn require_objects(&self) -> Result<&'a [ObjectSpec], StageError> {
        self.objects.ok_or_else(|| StageError::msg("needs object hypotheses (--objects)"))
    }
}

/// The outputs wired into a stage's input ports, in the order of its [`PortSpec`]s.
pub struct Inputs<'a> {
    pub(crate) ports: Vec<(&'static str, Vec<Output<'a>>)>,
}

impl<'a> Inputs<'a> {
    fn port(&self, name: &str) -> Result<&[Output<'a>], StageError> {
        self.ports
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| v.as_slice())
            .ok_or_else(|| StageError::msg(format!("input port `{name}` is not wired")))
    }
    fn one(&self, name: &str) -> Result<Output<'a>, StageError> {
        match self.port(name)? {
            [o] => Ok(*o),
            v => Err(StageError::msg(format!("input port `{name}` takes one stage, got {}", v.len()))),
        }
    }
    fn wrong(name: &str, want: PortKind, got: PortKind) -> StageError {
        StageError::msg(format!("input `{name}`: expected {}, got {}", want.name(), got.name()))
    }
    /// A grid belief input.
    pub fn grid(&self, name: &str) -> Result<&'a dyn GridBelief, StageError> {
        match self.one(name)? {
            Output::Grid(g) => Ok(g),
            o => Err(Self::wrong(name, PortKind::Grid, o.kind())),
        }
    }
    /// Every grid belief wired into a many-port.
    pub fn grids(&self, name: &str) -> Result<Vec<&'a dyn GridBelief>, StageError> {
        self.port(name)?
            .iter()
            .map(|o| match o {
                Output::Grid(g) => Ok(*g),
                o => Err(Self::wrong(name, PortKind::Grid, o.kind())),
            })
            .collect()
    }
    /// An evidence-field input.
    pub fn field(&self, name: &str) -> Result<&'a SparseField, StageError> {
        match self.one(name)? {
            Output::Field(f) => Ok(f),
            o => Err(Self::wrong(name, PortKind::Field, o.kind())),
        }
    }
    /// An object-belief input.
    pub fn objects(&self, name: &str) -> Result<&'a ObjectBelief, StageError> {
        match self.one(name)? {
            Output::Objects(f) => Ok(f),
            o => Err(Self::wrong(name, PortKind::Objects, o.kind())),
        }
    }
    /// A kinematics input.
    pub fn kinematics(&self, name: &str) -> Result<&'a Kinematics, StageError> {
        match self.one(name)? {
            Output::Kinematics(k) => Ok(k),
            o => Err(Self::wrong(name, PortKind::Kinematics, o.kind())),
        }
    }
}

/// What a stage sees when it fires.
pub struct TickContext<'a> {
    /// Tick index k since the start of the run.
    pub tick: u64,
    /// Tick time t_k = t_0 + k·Δt (ns).
    pub t_ns: i64,
    /// Δt (ns).
    pub dt_ns: i64,
    /// Observations at this tick.
    pub obs: &'a Observations,
    /// Upstream outputs.
    pub inputs: &'a Inputs<'a>,
}

/// A cue: observations in, fresh evidence out.
pub trait Cue: Send {
    /// Called once before the first tick.
    fn setup(&mut self, _ctx: &SetupContext<'_>) -> Result<(), StageError> {
        Ok(())
    }
    /// Recomputes the evidence; called each time the stage's trigger fires.
    fn evaluate(&mut self, ctx: &TickContext<'_>) -> Result<(), StageError>;
    /// The evidence from the latest evaluation.
    fn evidence(&self) -> Output<'_>;
}

/// A belief layer: state advanced tick by tick, exposed as a belief.
pub trait BeliefLayer: Send {
    /// Called once before the first tick.
    fn setup(&mut self, _ctx: &SetupContext<'_>) -> Result<(), StageError> {
        Ok(())
    }
    /// Advances the state by one firing of the stage's trigger.
    fn advance(&mut self, ctx: &TickContext<'_>) -> Result<(), StageError>;
    /// The current belief.
    fn belief(&self) -> Output<'_>;
}

/// A built stage.
pub enum Stage {
    /// A cue.
    Cue(Box<dyn Cue>),
    /// A belief layer.
    Layer(Box<dyn BeliefLayer>),
}

impl Stage {
    pub(crate) fn setup(&mut self, ctx: &SetupContext<'_>) -> Result<(), StageError> {
        match self {
            Stage::Cue(c) => c.setup(ctx),
            Stage::Layer(l) => l.setup(ctx),
        }
    }
    pub(crate) fn fire(&mut self, ctx: &TickContext<'_>) -> Result<(), StageError> {
        match self {
            Stage::Cue(c) => c.evaluate(ctx),
            Stage::Layer(l) => l.advance(ctx),
        }
    }
    /// The stage's output.
    pub fn output(&self) -> Output<'_> {
        match self {
            Stage::Cue(c) => c.evidence(),
            Stage::Layer(l) => l.belief(),
        }
    }
}

/// An input port a plugin declares.
#[derive(Debug, Clone, Copy)]
pub struct PortSpec {
    /// Key under the stage's `inputs` table.
    pub name: &'static str,
    /// What it accepts.
    pub kind: PortKind,
    /// Whether it takes a list of stages (`inputs.layers = ["a", "b"]`) rather than one name.
    pub many: bool,
    /// One-line meaning.
    pub doc: &'static str,
}

/// What a plugin registers with `inventory::submit!`.
pub struct PluginSpec {
    /// Dotted name used as `kind` in configs (e.g. `nav.synergy_layer`).
    pub name: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Paper section and equation it implements.
    pub paper: &'static str,
    /// Its parameters.
    pub params: &'static [ParamSpec],
    /// Its input ports.
    pub inputs: &'static [PortSpec],
    /// What it outputs.
    pub output: PortKind,
    /// Builds the stage from its parameter table (framework keys removed).
    pub build: fn(&toml::Table) -> Result<Stage, ParamError>,
    /// `module_path!()` of the registering file, to name both sides of a duplicate.
    pub module: &'static str,
}

inventory::collect!(PluginSpec);
