//! The plugin registry: `inventory` submissions frozen into a sorted map at start-up.
//!
//! `inventory` promises no order, so the registry is a `BTreeMap` by name; a duplicate name is an
//! error naming both registering modules, and an unknown name is answered with the sorted list of
//! valid ones.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use crate::plugin::PluginSpec;

/// All registered plugins, by name.
pub struct Registry {
    map: BTreeMap<&'static str, &'static PluginSpec>,
}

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
        Ok(Self { map })
    }

    /// The registry of every plugin linked into this program.
    pub fn global() -> Result<&'static Registry, String> {
        GLOBAL
            .get_or_init(|| Registry::from_specs(inventory::iter::<PluginSpec>))
            .as_ref()
            .map_err(Clone::clone)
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
