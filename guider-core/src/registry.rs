//! The plugin registry: `inventory` submissions frozen into a sorted map at start-up.
//!
//! `inventory` promises no order, so the registry is a `BTreeMap` by name; a duplicate name is an
//! error naming both registering modules, and an unknown name is answered with the sorted list of
//! valid ones.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use crate::plugin::{PluginSpec, SectionSpec};

/// All registered plugins, by name.
pub struct Registry {
    map: BTreeMap<&'static str, &'static PluginSpec>,
    sections: BTreeMap<&'static str, &'static SectionSpec>,
}

/// The core's own top-level config keys, which no section may take.
pub const CORE_TABLES: &[&str] = &[
    "extends",
    "scheduler",
    "map",
    "events",
    "defaults",
    "stages",
    "readout",
    "input",
];

static GLOBAL: OnceLock<Result<Registry, String>> = OnceLock::new();

impl Registry {
    /// Builds a registry from specs, rejecting duplicate names.
    pub fn from_specs(
        specs: impl IntoIterator<Item = &'static PluginSpec>,
    ) -> Result<Self, String> {
        let mut map: BTreeMap<&'static str, &'static PluginSpec> = BTreeMap::new();
        for s in specs {
            if let Some(prev) = map.insert(s.name, s) {
                return Err(format!(
                    "plugin name `{}` is registered twice: by {} and by {}",
                    s.name, prev.module, s.module
                ));
            }
        }
        Ok(Self {
            map,
            sections: BTreeMap::new(),
        })
    }

    /// Adds config sections, rejecting duplicate names, names the core uses, keys that are not
    /// parameters of every plugin listed, and plugins that are not registered.
    pub fn with_sections(
        mut self,
        sections: impl IntoIterator<Item = &'static SectionSpec>,
    ) -> Result<Self, String> {
        for s in sections {
            if CORE_TABLES.contains(&s.name) {
                return Err(format!(
                    "config section `[{}]` (registered by {}) has the name of a core table",
                    s.name, s.module
                ));
            }
            for plugin in s.plugins {
                let spec = self.get(plugin).map_err(|e| {
                    format!(
                        "config section `[{}]` (registered by {}): {e}",
                        s.name, s.module
                    )
                })?;
                if let Some(p) = s
                    .params
                    .iter()
                    .find(|p| !spec.params.iter().any(|q| q.key == p.key))
                {
                    return Err(format!(
                        "config section `[{}]` (registered by {}): key `{}` is not a parameter of plugin `{plugin}`",
                        s.name, s.module, p.key
                    ));
                }
            }
            if let Some(prev) = self.sections.insert(s.name, s) {
                return Err(format!(
                    "config section `[{}]` is registered twice: by {} and by {}",
                    s.name, prev.module, s.module
                ));
            }
        }
        Ok(self)
    }

    /// The registry of every plugin and config section linked into this program.
    pub fn global() -> Result<&'static Registry, String> {
        GLOBAL
            .get_or_init(|| {
                Registry::from_specs(inventory::iter::<PluginSpec>)?
                    .with_sections(inventory::iter::<SectionSpec>)
            })
            .as_ref()
            .map_err(Clone::clone)
    }

    /// A config section by name.
    pub fn section(&self, name: &str) -> Option<&'static SectionSpec> {
        self.sections.get(name).copied()
    }

    /// Config sections in name order.
    pub fn sections(&self) -> impl Iterator<Item = &'static SectionSpec> + '_ {
        self.sections.values().copied()
    }

    /// Looks up a plugin; the error lists every registered name.
    pub fn get(&self, name: &str) -> Result<&'static PluginSpec, String> {
        self.map.get(name).copied().ok_or_else(|| {
            format!(
                "unknown plugin `{name}`; registered plugins: {}",
                self.names().join(", ")
            )
        })
    }

    /// Sorted names.
    pub fn names(&self) -> Vec<&'static str> {
        self.map.keys().copied().collect()
    }

    /// Specs in name order.
    pub fn iter(&self) -> impl Iterator<Item = &'static PluginSpec> + '_ {
        self.map.values().copied()
    }
}
