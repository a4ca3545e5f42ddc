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
    /// The regions of interest (the config's `[readout] regions`, or those a recording names);
    /// empty when there are none.
    pub regions: &'a [crate::region::Region],
    /// The goals that compared predictors rank (the config's `[readout] goals`, else the regions a
    /// recording names): kept apart from [`regions`](Self::regions) so that one can change
    /// without the other (issue 14).
    pub goals: &'a [crate::region::Region],
    /// Where the run's observations come from, as `key → value` pairs the program reading them
    /// fills (a simulated trial's `participant`, `task`, `seed`, `world`); empty when unknown. A
    /// stage may refuse to run on data it must not see (a learned model on its own training
    /// trials).
    pub provenance: &'a std::collections::BTreeMap<String, String>,
    /// The base tick Δt (ns).
    pub dt_ns: i64,
}

impl<'a> SetupContext<'a> {
    /// The map, or an error saying this stage needs one.
    pub fn require_map(&self) -> Result<&'a MapContext, StageError> {
        self.map
            .ok_or_else(|| StageError::msg("needs an occupancy map (--map)"))
    }
    /// The objects, or an error saying this stage needs them.
    pub fn require_objects(&self) -> Result<&'a [ObjectSpec], StageError> {
        self.objects
            .ok_or_else(|| StageError::msg("needs object hypotheses (--objects)"))
    }
}

/// One upstream output as handed to a stage: borrowed from the upstream stage, or a view built
/// over that stage's own inputs.
pub enum Handle<'a> {
    /// A borrowed output.
    Out(Output<'a>),
    /// A grid view (see [`BeliefLayer::view`]).
    View(Box<dyn GridBelief + 'a>),
}

impl Handle<'_> {
    /// The output this handle stands for.
    pub fn output(&self) -> Output<'_> {
        match self {
            Handle::Out(o) => *o,
            Handle::View(v) => Output::Grid(v.as_ref()),
        }
    }
    /// The grid belief, if this is one.
    pub fn grid(&self) -> Option<&dyn GridBelief> {
        match self.output() {
            Output::Grid(g) => Some(g),
            _ => None,
        }
    }
}

/// The outputs wired into a stage's input ports, in the order of its [`PortSpec`]s.
pub struct Inputs<'a> {
    pub(crate) ports: Vec<(&'static str, Vec<Handle<'a>>)>,
}

impl<'a> Inputs<'a> {
    /// No inputs.
    pub fn empty() -> Self {
        Self { ports: Vec::new() }
    }
    fn port(&self, name: &str) -> Result<&[Handle<'a>], StageError> {
        self.ports
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| v.as_slice())
            .ok_or_else(|| StageError::msg(format!("input port `{name}` is not wired")))
    }
    fn one(&self, name: &str) -> Result<Output<'_>, StageError> {
        match self.port(name)? {
            [o] => Ok(o.output()),
            v => Err(StageError::msg(format!(
                "input port `{name}` takes one stage, got {}",
                v.len()
            ))),
        }
    }
    /// Every grid wired into a port, without allocating (non-grid handles are skipped; the loader
    /// has checked the kinds).
    pub fn grid_iter<'s>(&'s self, name: &'s str) -> impl Iterator<Item = &'s dyn GridBelief> + 's {
        self.ports
            .iter()
            .filter(move |(n, _)| *n == name)
            .flat_map(|(_, v)| v.iter().filter_map(|h| h.grid()))
    }
    fn wrong(name: &str, want: PortKind, got: PortKind) -> StageError {
        StageError::msg(format!(
            "input `{name}`: expected {}, got {}",
            want.name(),
            got.name()
        ))
    }
    /// A grid belief input.
    pub fn grid(&self, name: &str) -> Result<&dyn GridBelief, StageError> {
        match self.one(name)? {
            Output::Grid(g) => Ok(g),
            o => Err(Self::wrong(name, PortKind::Grid, o.kind())),
        }
    }
    /// Every grid belief wired into a many-port.
    pub fn grids(&self, name: &str) -> Result<Vec<&dyn GridBelief>, StageError> {
        self.port(name)?
            .iter()
            .map(|h| {
                h.grid()
                    .ok_or_else(|| Self::wrong(name, PortKind::Grid, h.output().kind()))
            })
            .collect()
    }
    /// An evidence-field input.
    pub fn field(&self, name: &str) -> Result<&SparseField, StageError> {
        match self.one(name)? {
            Output::Field(f) => Ok(f),
            o => Err(Self::wrong(name, PortKind::Field, o.kind())),
        }
    }
    /// An object-belief input.
    pub fn objects(&self, name: &str) -> Result<&ObjectBelief, StageError> {
        match self.one(name)? {
            Output::Objects(f) => Ok(f),
            o => Err(Self::wrong(name, PortKind::Objects, o.kind())),
        }
    }
    /// A point-cloud input.
    pub fn cloud(&self, name: &str) -> Result<&crate::perception::PointCloud, StageError> {
        match self.one(name)? {
            Output::Cloud(c) => Ok(c),
            o => Err(Self::wrong(name, PortKind::Cloud, o.kind())),
        }
    }
    /// Every point cloud wired into a many-port, in wiring order (an empty list is allowed).
    pub fn clouds(&self, name: &str) -> Result<Vec<&crate::perception::PointCloud>, StageError> {
        self.port(name)?
            .iter()
            .map(|h| match h.output() {
                Output::Cloud(c) => Ok(c),
                o => Err(Self::wrong(name, PortKind::Cloud, o.kind())),
            })
            .collect()
    }
    /// Every object list wired into a many-port, in wiring order (an empty list is allowed).
    pub fn detections(
        &self,
        name: &str,
    ) -> Result<Vec<&crate::perception::Detections>, StageError> {
        self.port(name)?
            .iter()
            .map(|h| match h.output() {
                Output::Detections(d) => Ok(d),
                o => Err(Self::wrong(name, PortKind::Detections, o.kind())),
            })
            .collect()
    }
    /// A saliency input.
    pub fn saliency(&self, name: &str) -> Result<&crate::perception::SaliencyMap, StageError> {
        match self.one(name)? {
            Output::Saliency(c) => Ok(c),
            o => Err(Self::wrong(name, PortKind::Saliency, o.kind())),
        }
    }
    /// An instance-masks input.
    pub fn instances(&self, name: &str) -> Result<&crate::perception::Instances, StageError> {
        match self.one(name)? {
            Output::Instances(c) => Ok(c),
            o => Err(Self::wrong(name, PortKind::Instances, o.kind())),
        }
    }
    /// A pixel-field input.
    pub fn pixels(&self, name: &str) -> Result<&crate::perception::PixelField, StageError> {
        match self.one(name)? {
            Output::Pixels(c) => Ok(c),
            o => Err(Self::wrong(name, PortKind::Pixels, o.kind())),
        }
    }
    /// Every feasibility result wired into a many-port, in wiring order.
    pub fn feasibility(
        &self,
        name: &str,
    ) -> Result<Vec<&crate::perception::Feasibility>, StageError> {
        self.port(name)?
            .iter()
            .map(|h| match h.output() {
                Output::Feasibility(f) => Ok(f),
                o => Err(Self::wrong(name, PortKind::Feasibility, o.kind())),
            })
            .collect()
    }
    /// A kinematics input.
    pub fn kinematics(&self, name: &str) -> Result<&Kinematics, StageError> {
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

impl TickContext<'_> {
    /// The tick's RGB-D snapshot, or an error saying the stage needs one (fire it on the
    /// `snapshot` event).
    pub fn snapshot(&self) -> Result<&crate::perception::Snapshot, StageError> {
        self.obs
            .snapshot
            .as_deref()
            .ok_or_else(|| StageError::msg("needs an RGB-D snapshot (trigger = \"snapshot\")"))
    }
}

/// A cue: observations in, fresh evidence out.
pub trait Cue: Send + Sync {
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
pub trait BeliefLayer: Send + Sync {
    /// Called once before the first tick.
    fn setup(&mut self, _ctx: &SetupContext<'_>) -> Result<(), StageError> {
        Ok(())
    }
    /// Advances the state by one firing of the stage's trigger.
    fn advance(&mut self, ctx: &TickContext<'_>) -> Result<(), StageError>;
    /// The current belief.
    fn belief(&self) -> Output<'_>;
    /// For a layer whose [`belief`](Self::belief) is [`Output::Deferred`]: the belief as a view
    /// over its inputs (for example the point-wise maximum of other layers), so that no map-sized
    /// copy is made per update.
    fn view<'a>(&'a self, _inputs: Inputs<'a>) -> Option<Box<dyn GridBelief + 'a>> {
        None
    }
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
    /// The stage's own output ([`Output::Deferred`] for a view layer).
    pub fn output(&self) -> Output<'_> {
        match self {
            Stage::Cue(c) => c.evidence(),
            Stage::Layer(l) => l.belief(),
        }
    }
    pub(crate) fn view<'a>(&'a self, inputs: Inputs<'a>) -> Option<Box<dyn GridBelief + 'a>> {
        match self {
            Stage::Cue(_) => None,
            Stage::Layer(l) => l.view(inputs),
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

/// A top-level config table that a family of plugins shares, registered by that family's crate
/// with `inventory::submit!` (the core knows none by name). Each key of the table is the value
/// of the parameter of the same name for every enabled stage whose plugin is in [`plugins`]
/// and does not set it: a stage's own key wins over the section, the section over
/// `[defaults]`. Keys not in [`params`] are errors at their line, as is a section that no
/// enabled stage reads.
///
/// [`plugins`]: SectionSpec::plugins
/// [`params`]: SectionSpec::params
pub struct SectionSpec {
    /// The table's name (`[onnx]` is `onnx`); not one of the core's own top-level keys.
    pub name: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Its keys, each also a parameter of the plugins below (`unit = "path"` resolves against
    /// the file that sets it, as in a stage).
    pub params: &'static [ParamSpec],
    /// The plugins whose stages it reaches.
    pub plugins: &'static [&'static str],
    /// `module_path!()` of the registering file.
    pub module: &'static str,
}

inventory::collect!(SectionSpec);
