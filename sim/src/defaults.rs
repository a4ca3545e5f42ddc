//! The built-in benchmark: the warehouse world, the five task scripts T1-T5 and the five operator
//! styles, embedded from the configuration files.
//!
//! Paths are relative to this file: in the scratch crate the files live in `../configs/`; in the
//! workspace (crate at `sim/`, configs at the workspace root) change `../configs/` to
//! `../../configs/` in the six `include_str!` below.

use crate::error::SimError;
use crate::operator::Population;
use crate::task::Task;
use crate::world::World;

/// `configs/worlds/warehouse.toml`.
pub const WAREHOUSE_TOML: &str = include_str!("../../configs/worlds/warehouse.toml");
/// `configs/operators/styles.toml`.
pub const OPERATORS_TOML: &str = include_str!("../../configs/operators/styles.toml");
/// `configs/tasks/T1.toml` … `T5.toml`, by name.
pub const TASK_TOMLS: [(&str, &str); 5] = [
    ("T1", include_str!("../../configs/tasks/T1.toml")),
    ("T2", include_str!("../../configs/tasks/T2.toml")),
    ("T3", include_str!("../../configs/tasks/T3.toml")),
    ("T4", include_str!("../../configs/tasks/T4.toml")),
    ("T5", include_str!("../../configs/tasks/T5.toml")),
];

/// The built-in warehouse.
pub fn warehouse() -> Result<World, SimError> {
    World::from_toml_str(WAREHOUSE_TOML)
}

/// The text of built-in task `name` (`T1` … `T5`).
pub fn task_toml(name: &str) -> Option<&'static str> {
    TASK_TOMLS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// Built-in task `name`; an unknown name lists the valid ones.
pub fn task(name: &str) -> Result<Task, SimError> {
    let text = task_toml(name).ok_or_else(|| {
        SimError::invalid(
            "task",
            "name",
            format!(
                "no built-in task `{name}`; the built-in tasks are {:?}",
                TASK_TOMLS.iter().map(|(n, _)| *n).collect::<Vec<_>>()
            ),
        )
    })?;
    Task::from_toml_str(text)
}

/// All built-in tasks, T1 … T5.
pub fn tasks() -> Result<Vec<Task>, SimError> {
    TASK_TOMLS
        .iter()
        .map(|(_, t)| Task::from_toml_str(t))
        .collect()
}

/// The five built-in operator styles.
pub fn population() -> Result<Population, SimError> {
    Population::from_toml_str(OPERATORS_TOML)
}
