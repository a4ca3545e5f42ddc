//! Task scripts (paper §"Experimental Tasks", T1-T5): the instruction at the start (a region and,
//! possibly, an object) and the cues that change it, each with the moment it is given. New tasks
//! are new TOML files.
//!
//! A cue is given when its trigger fires:
//! - `arrival`: the robot has come to rest at the current goal's approach pose;
//! - `distance_remaining` (value, m): the remaining route to the current goal is at most `value`;
//! - `time` (value, s): `value` seconds after the trial start;
//! - `reach_fraction` (value in (0, 1]): that fraction of the current reach (from its start to
//!   its planned arrival above the object) has elapsed;
//! - `reach_arrival`: the arm has arrived at the current object (at its grasp point, or at the
//!   point where the jaws touch its top when it is too wide to grasp) and tried for a while.
//!
//! The first three are navigation cues and must change the region; the last two are
//! manipulation cues, must keep the region and must name a new object. Navigation cues come
//! first. The goal after the last navigation cue must name an object (the one to grasp). An object
//! is named directly (`object`) or by participant (`object_by_participant`: participant k takes
//! entry (k − 1) mod n), so that T3's cubes vary with the participant index.

use std::collections::BTreeSet;

use guider_core::Range;
use serde::Deserialize;

use crate::error::{check, parse_toml, SimError};
use crate::world::World;

const FILE: &str = "task";

/// A task file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    /// Task name (e.g. `T2`). Required, non-empty.
    pub name: String,
    /// Free text. Default empty.
    #[serde(default)]
    pub description: String,
    /// The instruction at the start.
    pub start: GoalSpec,
    /// The cues, in the order they are given. Default none.
    #[serde(default)]
    pub cues: Vec<CueSpec>,
}

/// The instruction at the start.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    /// Region name. Required.
    pub region: String,
    /// The object to grasp. Default none (only a region is instructed); not with
    /// `object_by_participant`.
    #[serde(default)]
    pub object: Option<String>,
    /// The object by participant: entry (k − 1) mod n for participant k. Default none; not
    /// empty; not with `object`.
    #[serde(default)]
    pub object_by_participant: Option<Vec<String>>,
}

/// A cue: when it is given and the new goal.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CueSpec {
    /// Name (in the events). Required, unique.
    pub name: String,
    /// When the cue is given.
    pub when: TriggerSpec,
    /// The new region. Required for navigation cues (and different from the current one);
    /// absent or unchanged for manipulation cues.
    #[serde(default)]
    pub region: Option<String>,
    /// The new object. Default none; not with `object_by_participant`.
    #[serde(default)]
    pub object: Option<String>,
    /// The new object by participant (as in the start goal). Default none.
    #[serde(default)]
    pub object_by_participant: Option<Vec<String>>,
}

/// A cue trigger.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TriggerSpec {
    /// What fires the cue.
    pub event: TriggerEvent,
    /// The trigger's parameter: m for `distance_remaining` ((0, 1000]), s for `time`
    /// ([0, 3600]), fraction for `reach_fraction` ((0, 1]); absent for `arrival` and
    /// `reach_arrival`.
    #[serde(default)]
    pub value: Option<f64>,
}

/// What fires a cue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TriggerEvent {
    /// Arrival (at rest) at the current goal's approach pose.
    Arrival,
    /// The remaining route is at most `value` m.
    DistanceRemaining,
    /// `value` s after the trial start.
    Time,
    /// A fraction `value` of the current reach has elapsed.
    ReachFraction,
    /// The arm has arrived at the current object.
    ReachArrival,
}

impl TriggerEvent {
    /// Whether this is a navigation-phase trigger.
    pub fn is_navigation(self) -> bool {
        matches!(
            self,
            TriggerEvent::Arrival | TriggerEvent::DistanceRemaining | TriggerEvent::Time
        )
    }
}

/// A resolved trigger.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger {
    /// At rest at the goal.
    Arrival,
    /// Remaining route ≤ this (m).
    DistanceRemaining(f64),
    /// This many ns after the start.
    Time(i64),
    /// This fraction of the reach.
    ReachFraction(f64),
    /// Arm at the object.
    ReachArrival,
}

/// A goal for one participant: region index and object name.
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    /// Index into the world's regions.
    pub region: usize,
    /// Object name (in that region's scene).
    pub object: Option<String>,
}

/// A cue for one participant.
#[derive(Debug, Clone, PartialEq)]
pub struct Cue {
    /// Name.
    pub name: String,
    /// When.
    pub trigger: Trigger,
    /// The new goal.
    pub goal: Goal,
}

/// A task resolved for one participant in one world.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedTask {
    /// Task name.
    pub name: String,
    /// The instruction at the start.
    pub start: Goal,
    /// Navigation cues, in order.
    pub nav_cues: Vec<Cue>,
    /// Manipulation cues, in order.
    pub arm_cues: Vec<Cue>,
}

/// A validated task.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    spec: TaskSpec,
}

fn pick(object: &Option<String>, by: &Option<Vec<String>>, participant: u32) -> Option<String> {
    match (object, by) {
        (Some(o), _) => Some(o.clone()),
        (None, Some(list)) if !list.is_empty() => {
            let i = (participant.max(1) as usize - 1) % list.len();
            Some(list[i].clone())
        }
        _ => None,
    }
}

fn check_object_keys(
    key: &str,
    object: &Option<String>,
    by: &Option<Vec<String>>,
) -> Result<(), SimError> {
    match (object, by) {
        (Some(_), Some(_)) => Err(SimError::invalid(
            FILE,
            format!("{key}.object_by_participant"),
            "give either `object` or `object_by_participant`, not both",
        )),
        (Some(o), None) if o.trim().is_empty() => Err(SimError::invalid(
            FILE,
            format!("{key}.object"),
            "must not be empty",
        )),
        (None, Some(l)) if l.is_empty() || l.iter().any(|o| o.trim().is_empty()) => {
            Err(SimError::invalid(
                FILE,
                format!("{key}.object_by_participant"),
                "must list at least one object, none empty",
            ))
        }
        _ => Ok(()),
    }
}

/// The number of participants after which every object choice repeats (the product of the
/// list lengths, at most 10⁴ for the checks).
fn period(spec: &TaskSpec) -> u32 {
    let lens = std::iter::once(&spec.start.object_by_participant)
        .chain(spec.cues.iter().map(|c| &c.object_by_participant))
        .filter_map(|l| l.as_ref().map(|l| l.len().max(1) as u64));
    lens.fold(1u64, |a, b| (a * b).min(10_000)) as u32
}

impl Task {
    /// Parses and validates a task file.
    pub fn from_toml_str(text: &str) -> Result<Task, SimError> {
        Task::from_spec(parse_toml(FILE, text)?)
    }

    /// Validates a task description (independently of any world).
    pub fn from_spec(spec: TaskSpec) -> Result<Task, SimError> {
        if spec.name.trim().is_empty() {
            return Err(SimError::invalid(FILE, "name", "must not be empty"));
        }
        if spec.start.region.trim().is_empty() {
            return Err(SimError::invalid(FILE, "start.region", "must not be empty"));
        }
        check_object_keys(
            "start",
            &spec.start.object,
            &spec.start.object_by_participant,
        )?;
        let mut names = BTreeSet::new();
        let mut in_manipulation = false;
        for (i, c) in spec.cues.iter().enumerate() {
            let key = format!("cues[{i}]");
            if c.name.trim().is_empty() || !names.insert(c.name.as_str()) {
                return Err(SimError::invalid(
                    FILE,
                    format!("{key}.name"),
                    format!("`{}` must be non-empty and unique", c.name),
                ));
            }
            check_object_keys(&key, &c.object, &c.object_by_participant)?;
            let v = c.when.value;
            let vkey = format!("{key}.when.value");
            match (c.when.event, v) {
                (TriggerEvent::Arrival | TriggerEvent::ReachArrival, Some(_)) => {
                    return Err(SimError::invalid(FILE, vkey, "this trigger takes no value"));
                }
                (TriggerEvent::Arrival | TriggerEvent::ReachArrival, None) => {}
                (_, None) => {
                    return Err(SimError::invalid(FILE, vkey, "this trigger needs a value"));
                }
                (TriggerEvent::DistanceRemaining, Some(x)) => {
                    check(FILE, vkey, x, Range::new(0.0, false, 1000.0, true))?
                }
                (TriggerEvent::Time, Some(x)) => {
                    check(FILE, vkey, x, Range::new(0.0, true, 3600.0, true))?
                }
                (TriggerEvent::ReachFraction, Some(x)) => {
                    check(FILE, vkey, x, Range::new(0.0, false, 1.0, true))?
                }
            }
            let nav = c.when.event.is_navigation();
            if nav && in_manipulation {
                return Err(SimError::invalid(
                    FILE,
                    format!("{key}.when.event"),
                    "a navigation cue cannot follow a manipulation cue",
                ));
            }
            in_manipulation |= !nav;
        }
        let task = Task { spec };
        // The phase rules depend on the participant only through the object lists.
        for k in 1..=period(&task.spec) {
            task.phase_rules(k)?;
        }
        Ok(task)
    }

    /// The task's name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// The description.
    pub fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    /// Checks, for participant k, that navigation cues change the region, manipulation cues keep
    /// it and change the object, and the manipulation phase has an object.
    fn phase_rules(&self, k: u32) -> Result<(), SimError> {
        let s = &self.spec;
        let mut region = s.start.region.clone();
        let mut object = pick(&s.start.object, &s.start.object_by_participant, k);
        let mut checked_final = false;
        for (i, c) in s.cues.iter().enumerate() {
            let key = format!("cues[{i}]");
            let new_obj = pick(&c.object, &c.object_by_participant, k);
            if c.when.event.is_navigation() {
                match &c.region {
                    Some(r) if *r != region => region = r.clone(),
                    _ => {
                        return Err(SimError::invalid(
                            FILE,
                            format!("{key}.region"),
                            format!("a navigation cue must name a new region (the current one is `{region}`)"),
                        ))
                    }
                }
                object = new_obj;
            } else {
                if !checked_final && object.is_none() {
                    return Err(SimError::invalid(
                        FILE,
                        key.to_string(),
                        "the goal when the manipulation phase starts names no object to reach for",
                    ));
                }
                checked_final = true;
                if c.region.as_ref().is_some_and(|r| *r != region) {
                    return Err(SimError::invalid(
                        FILE,
                        format!("{key}.region"),
                        format!("a manipulation cue cannot change the region (`{region}`); use a navigation trigger"),
                    ));
                }
                match new_obj {
                    Some(o) if Some(&o) != object.as_ref() => object = Some(o),
                    Some(o) => {
                        return Err(SimError::invalid(
                            FILE,
                            format!("{key}.object"),
                            format!(
                                "participant {k}: the cue names `{o}`, the object already intended"
                            ),
                        ))
                    }
                    None => {
                        return Err(SimError::invalid(
                            FILE,
                            format!("{key}.object"),
                            "a manipulation cue must name the new object",
                        ))
                    }
                }
            }
        }
        if object.is_none() {
            let key = if s.cues.is_empty() {
                "start.object".to_string()
            } else {
                format!("cues[{}].object", s.cues.len() - 1)
            };
            return Err(SimError::invalid(
                FILE,
                key,
                "the final goal names no object to grasp",
            ));
        }
        Ok(())
    }

    /// The task for participant `participant` in `world`: region names become indices, objects
    /// are chosen and checked against the region's scene.
    pub fn resolve(&self, world: &World, participant: u32) -> Result<ResolvedTask, SimError> {
        let s = &self.spec;
        let err = |key: String, message: String| SimError::TaskWorld {
            task: s.name.clone(),
            world: world.name().to_string(),
            key,
            message,
        };
        let region_of = |key: &str, name: &str| {
            world.region_index(name).ok_or_else(|| {
                let valid: Vec<&str> = world.regions().iter().map(|r| r.name.as_str()).collect();
                err(
                    format!("{key}.region"),
                    format!("no region `{name}`; the world has {valid:?}"),
                )
            })
        };
        let object_in = |key: &str, region: usize, o: Option<String>| match o {
            None => Ok(None),
            Some(o) => {
                if world.object_names(region).contains(&o.as_str()) {
                    Ok(Some(o))
                } else {
                    Err(err(
                        format!("{key}.object"),
                        format!(
                            "no object `{o}` in region `{}`; it has {:?}",
                            world.regions()[region].name,
                            world.object_names(region)
                        ),
                    ))
                }
            }
        };
        let r0 = region_of("start", &s.start.region)?;
        let start = Goal {
            region: r0,
            object: object_in(
                "start",
                r0,
                pick(&s.start.object, &s.start.object_by_participant, participant),
            )?,
        };
        let mut region = r0;
        let (mut nav_cues, mut arm_cues) = (Vec::new(), Vec::new());
        for (i, c) in s.cues.iter().enumerate() {
            let key = format!("cues[{i}]");
            if let Some(r) = &c.region {
                region = region_of(&key, r)?;
            }
            let object = object_in(
                &key,
                region,
                pick(&c.object, &c.object_by_participant, participant),
            )?;
            let v = c.when.value.unwrap_or(0.0);
            let trigger = match c.when.event {
                TriggerEvent::Arrival => Trigger::Arrival,
                TriggerEvent::DistanceRemaining => Trigger::DistanceRemaining(v),
                TriggerEvent::Time => Trigger::Time((v * 1e9).round() as i64),
                TriggerEvent::ReachFraction => Trigger::ReachFraction(v),
                TriggerEvent::ReachArrival => Trigger::ReachArrival,
            };
            let cue = Cue {
                name: c.name.clone(),
                trigger,
                goal: Goal { region, object },
            };
            if c.when.event.is_navigation() {
                nav_cues.push(cue);
            } else {
                arm_cues.push(cue);
            }
        }
        Ok(ResolvedTask {
            name: s.name.clone(),
            start,
            nav_cues,
            arm_cues,
        })
    }

    /// Checks that the task fits the world for every participant (every object choice).
    pub fn check_world(&self, world: &World) -> Result<(), SimError> {
        for k in 1..=period(&self.spec) {
            self.resolve(world, k)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn participant_lists_cycle() {
        let t = Task::from_toml_str(crate::defaults::task_toml("T3").unwrap()).unwrap();
        let first: Vec<String> = (1..=6)
            .map(|k| pick(&t.spec.start.object, &t.spec.start.object_by_participant, k).unwrap())
            .collect();
        assert_eq!(first[0], first[3]);
        assert_ne!(first[0], first[1]);
        for k in 1..=6 {
            let a = pick(&t.spec.start.object, &t.spec.start.object_by_participant, k);
            let b = pick(
                &t.spec.cues[0].object,
                &t.spec.cues[0].object_by_participant,
                k,
            );
            assert_ne!(a, b, "participant {k}");
        }
    }

    #[test]
    fn phase_rules_name_the_key() {
        let bad = r#"
name = "X"
[start]
region = "R1"
[[cues]]
name = "c"
when = { event = "reach_fraction", value = 0.5 }
object = "drill"
"#;
        let e = Task::from_toml_str(bad).unwrap_err();
        assert_eq!(e.key(), Some("cues[0]"), "{e}");
        let same_region = r#"
name = "X"
[start]
region = "R1"
[[cues]]
name = "c"
when = { event = "arrival" }
region = "R1"
object = "drill"
"#;
        assert_eq!(
            Task::from_toml_str(same_region).unwrap_err().key(),
            Some("cues[0].region")
        );
        let value = r#"
name = "X"
[start]
region = "R1"
object = "drill"
[[cues]]
name = "c"
when = { event = "time" }
region = "R2"
object = "fruit"
"#;
        assert_eq!(
            Task::from_toml_str(value).unwrap_err().key(),
            Some("cues[0].when.value")
        );
        let unknown = "name = \"X\"\n[start]\nregion = \"R1\"\nobject = \"d\"\ncolour = 3\n";
        assert!(Task::from_toml_str(unknown)
            .unwrap_err()
            .to_string()
            .contains("colour"));
    }
}
