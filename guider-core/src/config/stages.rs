//! `[stages.<name>]`: each stage's framework keys (`enabled`, `kind`, `trigger`, `inputs`), its
//! parameters completed from the plugin sections and `[defaults]`, and the plugin's `build`; then
//! the check that every section and default reached some stage.

use std::collections::{BTreeMap, BTreeSet};

use crate::error::ConfigError;
use crate::plugin::{PluginSpec, SectionSpec, Stage};
use crate::registry::Registry;

use super::located::Ctx;
use super::EventDef;

/// A built stage whose inputs are still wired by name.
pub(super) struct Pending {
    /// Stage name.
    pub(super) name: String,
    /// Its plugin.
    pub(super) spec: &'static PluginSpec,
    /// Index into the events.
    pub(super) trigger: usize,
    /// Input ports, each wired to stage names, in the plugin's port order.
    pub(super) wiring: Vec<(&'static str, Vec<String>)>,
    /// The plugin's parameter table as resolved (framework keys removed).
    pub(super) params: toml::Table,
    /// The built stage.
    pub(super) stage: Stage,
}

/// What the config's parameter sources give every stage: the plugin sections with their tables
/// and `[defaults]`.
pub(super) struct Shared<'a> {
    /// The plugin sections the file sets.
    pub(super) sections: &'a [(&'static SectionSpec, toml::Table)],
    /// `[defaults]`.
    pub(super) defaults: &'a toml::Table,
}

/// Which sections and defaults some enabled stage took.
#[derive(Default)]
struct Used {
    sections: BTreeSet<&'static str>,
    defaults: BTreeSet<String>,
}

/// The stages of a config: the enabled ones built (by name), the names of the disabled ones.
pub(super) struct Stages {
    /// Enabled stages, by name.
    pub(super) pending: BTreeMap<String, Pending>,
    /// Stages with `enabled = false`.
    pub(super) disabled: BTreeSet<String>,
}

/// Removes `[stages]` from `top` and builds every enabled stage, in name order.
pub(super) fn take(
    cx: &Ctx<'_>,
    top: &mut toml::Table,
    registry: &Registry,
    events: &[EventDef],
    shared: &Shared<'_>,
) -> Result<Stages, ConfigError> {
    let mut out = Stages {
        pending: BTreeMap::new(),
        disabled: BTreeSet::new(),
    };
    let mut used = Used::default();
    for (name, v) in cx.take_table(top, "stages", "a table")? {
        let key = format!("stages.{name}");
        let toml::Value::Table(t) = v else {
            return Err(cx.err(key, format!("expected a table, found {}", v.type_str())));
        };
        match stage(cx, &name, t, registry, events, shared, &mut used)? {
            Some(p) => {
                out.pending.insert(name, p);
            }
            None => {
                out.disabled.insert(name);
            }
        }
    }
    check_used(cx, shared, &used)?;
    Ok(out)
}

/// One stage table: `None` when it is disabled.
fn stage(
    cx: &Ctx<'_>,
    name: &str,
    mut t: toml::Table,
    registry: &Registry,
    events: &[EventDef],
    shared: &Shared<'_>,
    used: &mut Used,
) -> Result<Option<Pending>, ConfigError> {
    let key = format!("stages.{name}");
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Err(cx.err(
            key,
            "a stage name may hold only letters, digits, `_` and `-` (it names output files)",
        ));
    }
    if !enabled(cx, &key, &mut t)? {
        return Ok(None);
    }
    let spec = kind(cx, &key, &mut t, registry)?;
    let trigger = trigger(cx, &key, &mut t, events)?;
    let wiring = super::wiring::take_ports(cx, &key, spec, &mut t)?;
    let from_section = fill_params(cx, &key, spec, &mut t, shared, used);
    let stage = (spec.build)(&t).map_err(|e| {
        // A value that came from a section or from `[defaults]` is reported there.
        if let Some(sec) = from_section.get(e.key.as_str()) {
            cx.param(sec, e)
        } else if !e.key.is_empty()
            && shared.defaults.contains_key(&e.key)
            && cx.origins.get(&format!("{key}.{}", e.key)).is_none()
        {
            cx.param("defaults", e)
        } else {
            cx.param(&key, e)
        }
    })?;
    Ok(Some(Pending {
        name: name.to_string(),
        spec,
        trigger,
        wiring,
        params: t,
        stage,
    }))
}

/// Removes `enabled` (true when absent); disabling a stage that no file defines is an error.
fn enabled(cx: &Ctx<'_>, key: &str, t: &mut toml::Table) -> Result<bool, ConfigError> {
    match t.remove("enabled") {
        None | Some(toml::Value::Boolean(true)) => Ok(true),
        Some(toml::Value::Boolean(false)) if !t.contains_key("kind") => Err(cx.err(
            format!("{key}.enabled"),
            "disables a stage that no file defines (it has no `kind`); check the stage name",
        )),
        Some(toml::Value::Boolean(false)) => Ok(false),
        Some(v) => Err(cx.err(
            format!("{key}.enabled"),
            format!("expected true or false, found {}", v.type_str()),
        )),
    }
}

/// Removes `kind` and finds its plugin.
fn kind(
    cx: &Ctx<'_>,
    key: &str,
    t: &mut toml::Table,
    registry: &Registry,
) -> Result<&'static PluginSpec, ConfigError> {
    let kind = match t.remove("kind") {
        Some(toml::Value::String(s)) => s,
        Some(v) => {
            return Err(cx.err(
                format!("{key}.kind"),
                format!("expected a plugin name string, found {}", v.type_str()),
            ))
        }
        None => {
            // A file that extends nothing and names no plugin was most likely meant as a
            // variant of another config (an ablation variant, a tuned copy): say so first.
            let standalone = cx.origins.values().all(|l| l.file == cx.path);
            let hint = if standalone {
                " (this file extends no config: to change a base config's parameters, add `extends = \"BASE.toml\"`)"
            } else {
                ""
            };
            return Err(cx.err(
                key,
                format!(
                    "missing `kind`{hint}; registered plugins: {}",
                    registry.names().join(", ")
                ),
            ));
        }
    };
    registry
        .get(&kind)
        .map_err(|m| cx.err(format!("{key}.kind"), m))
}

/// Removes `trigger` (the `tick` event, index 0, when absent) and finds its event.
fn trigger(
    cx: &Ctx<'_>,
    key: &str,
    t: &mut toml::Table,
    events: &[EventDef],
) -> Result<usize, ConfigError> {
    match t.remove("trigger") {
        None => Ok(0),
        Some(toml::Value::String(s)) => events.iter().position(|e| e.name == s).ok_or_else(|| {
            let names: Vec<&str> = events.iter().map(|e| e.name.as_str()).collect();
            cx.err(
                format!("{key}.trigger"),
                format!("unknown event `{s}`; defined events: {}", names.join(", ")),
            )
        }),
        Some(v) => Err(cx.err(
            format!("{key}.trigger"),
            format!("expected an event name string, found {}", v.type_str()),
        )),
    }
}

/// Completes a stage's parameters: its own path parameters resolved against the file that set
/// them, then the keys of the plugin sections that reach its plugin, then `[defaults]` (a stage's
/// own key wins over a section, a section over `[defaults]`). Returns the section each
/// section-given key came from.
fn fill_params(
    cx: &Ctx<'_>,
    key: &str,
    spec: &'static PluginSpec,
    t: &mut toml::Table,
    shared: &Shared<'_>,
    used: &mut Used,
) -> BTreeMap<&'static str, &'static str> {
    for p in spec.params {
        if let Some(v) = t.get_mut(p.key) {
            cx.resolve_param(p, &format!("{key}.{}", p.key), v);
        }
    }
    let mut from_section: BTreeMap<&'static str, &'static str> = BTreeMap::new();
    for (sec, table) in shared.sections {
        if !sec.plugins.contains(&spec.name) {
            continue;
        }
        used.sections.insert(sec.name);
        for p in sec.params {
            let Some(v) = table.get(p.key) else {
                continue;
            };
            if t.contains_key(p.key) {
                continue;
            }
            let mut v = v.clone();
            cx.resolve_param(p, &format!("{}.{}", sec.name, p.key), &mut v);
            t.insert(p.key.to_string(), v);
            from_section.insert(p.key, sec.name);
        }
    }
    for p in spec.params {
        let Some(v) = shared.defaults.get(p.key) else {
            continue;
        };
        used.defaults.insert(p.key.to_string());
        if t.contains_key(p.key) {
            continue;
        }
        let mut v = v.clone();
        cx.resolve_param(p, &format!("defaults.{}", p.key), &mut v);
        t.insert(p.key.to_string(), v);
    }
    from_section
}

/// A plugin section or a default that no enabled stage took is an error (a typo would otherwise
/// be silent).
fn check_used(cx: &Ctx<'_>, shared: &Shared<'_>, used: &Used) -> Result<(), ConfigError> {
    if let Some((sec, _)) = shared
        .sections
        .iter()
        .find(|(s, _)| !used.sections.contains(s.name))
    {
        return Err(cx.err(
            sec.name,
            format!(
                "no enabled stage reads this section (it reaches plugins {})",
                sec.plugins
                    .iter()
                    .map(|p| format!("`{p}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    if let Some(k) = shared.defaults.keys().find(|k| !used.defaults.contains(*k)) {
        return Err(cx.err(
            format!("defaults.{k}"),
            "no enabled stage's plugin takes this parameter (see `guider plugins`)",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::config::mock::{self, plan, plan_err};

    fn params_of(text: &str, stage: &str) -> toml::Table {
        let p = plan(text).unwrap();
        let i = p.stage_index(stage).unwrap();
        p.stages[i].params.clone()
    }

    #[test]
    fn a_stage_key_wins_over_its_section_and_the_section_over_defaults() {
        let text = "[shared]\ngain = 2.0\n[defaults]\ngain = 3.0\n\
                    [stages.a]\nkind = \"test.source\"\n\
                    [stages.b]\nkind = \"test.source\"\ngain = 4.0\n\
                    [stages.c]\nkind = \"test.layer\"\ninputs = { grid = \"a\", extra = [] }\n";
        assert_eq!(params_of(text, "a")["gain"].as_float(), Some(2.0));
        assert_eq!(params_of(text, "b")["gain"].as_float(), Some(4.0));
        // `[shared]` reaches `test.source` only.
        assert_eq!(params_of(text, "c")["gain"].as_float(), Some(3.0));
        // Framework keys are not parameters.
        assert!(!params_of(text, "c").contains_key("inputs"));
    }

    #[test]
    fn a_bad_value_is_reported_where_it_was_written() {
        let stages = "[stages.a]\nkind = \"test.source\"\n";
        assert_eq!(
            plan_err(&format!("[shared]\ngain = -1.0\n{stages}")),
            "f.toml:2: key `shared.gain`: -1 is outside the valid range (0, inf)"
        );
        assert_eq!(
            plan_err(&format!("[defaults]\ngain = 0.0\n{stages}")),
            "f.toml:2: key `defaults.gain`: 0 is outside the valid range (0, inf)"
        );
        assert_eq!(
            plan_err(&format!("{stages}gain = 0.0\n")),
            "f.toml:3: key `stages.a.gain`: 0 is outside the valid range (0, inf)"
        );
        assert!(plan_err(&format!("{stages}gian = 1.0\n"))
            .starts_with("f.toml:3: key `stages.a.gian`: unknown key;"));
    }

    #[test]
    fn path_parameters_resolve_against_the_file_that_set_them() {
        let text = "[defaults]\nmodel = \"../m.onnx\"\n[stages.a]\nkind = \"test.source\"\n\
                    [stages.b]\nkind = \"test.source\"\nmodel = \"sub/n.onnx\"\n";
        let p = crate::config::load_config_str(
            text,
            std::path::Path::new("cfg/x/f.toml"),
            &crate::config::mock::registry(),
        )
        .unwrap();
        let model = |s: &str| {
            p.stages[p.stage_index(s).unwrap()].params["model"]
                .as_str()
                .unwrap()
                .to_string()
        };
        assert_eq!(model("a"), "cfg/m.onnx");
        assert_eq!(model("b"), "cfg/x/sub/n.onnx");
    }

    #[test]
    fn unread_sections_and_defaults_are_errors() {
        assert_eq!(
            plan_err("[shared]\ngain = 2.0\n"),
            "f.toml:1: key `shared`: no enabled stage reads this section (it reaches plugins `test.source`)"
        );
        assert_eq!(
            plan_err("[defaults]\ngain = 2.0\n[stages.k]\nkind = \"test.kin\"\n"),
            "f.toml:2: key `defaults.gain`: no enabled stage's plugin takes this parameter (see `guider plugins`)"
        );
        // A disabled stage reads nothing.
        assert_eq!(
            plan_err("[shared]\ngain = 2.0\n[stages.a]\nkind = \"test.source\"\nenabled = false\n"),
            "f.toml:1: key `shared`: no enabled stage reads this section (it reaches plugins `test.source`)"
        );
    }

    #[test]
    fn framework_keys_are_checked_in_order() {
        assert_eq!(
            plan_err("[stages.\"a b\"]\nkind = \"test.kin\"\n"),
            "f.toml:1: key `stages.a b`: a stage name may hold only letters, digits, `_` and `-` (it names output files)"
        );
        assert_eq!(
            plan_err("[stages.a]\nenabled = false\n"),
            "f.toml:2: key `stages.a.enabled`: disables a stage that no file defines (it has no `kind`); check the stage name"
        );
        assert_eq!(
            plan_err("[stages.a]\nkind = \"test.kin\"\nenabled = 1\n"),
            "f.toml:3: key `stages.a.enabled`: expected true or false, found integer"
        );
        assert_eq!(
            plan_err("[stages.a]\ntrigger = \"tick\"\n"),
            "f.toml:1: key `stages.a`: missing `kind` (this file extends no config: to change a base config's parameters, add `extends = \"BASE.toml\"`); registered plugins: test.kin, test.layer, test.max, test.source"
        );
        assert_eq!(
            plan_err("[stages.a]\nkind = 3\n"),
            "f.toml:2: key `stages.a.kind`: expected a plugin name string, found integer"
        );
        assert_eq!(
            plan_err("[stages.a]\nkind = \"test.nope\"\n"),
            "f.toml:2: key `stages.a.kind`: unknown plugin `test.nope`; registered plugins: test.kin, test.layer, test.max, test.source"
        );
        assert_eq!(
            plan_err("[stages.a]\nkind = \"test.kin\"\ntrigger = \"later\"\n"),
            "f.toml:3: key `stages.a.trigger`: unknown event `later`; defined events: tick, odom, tcp, snapshot"
        );
        assert_eq!(
            plan_err("[stages.a]\nkind = \"test.kin\"\ntrigger = 1\n"),
            "f.toml:3: key `stages.a.trigger`: expected an event name string, found integer"
        );
        assert_eq!(
            plan_err("[stages]\na = 1\n"),
            "f.toml:2: key `stages.a`: expected a table, found integer"
        );
    }

    #[test]
    fn a_missing_kind_in_a_file_that_extends_a_base_gets_no_extends_hint() {
        let d = std::env::temp_dir().join(format!("guider-core-stages-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("base.toml"), "[stages.a]\nkind = \"test.kin\"\n").unwrap();
        let child = d.join("child.toml");
        std::fs::write(
            &child,
            "extends = \"base.toml\"\n[stages.b]\ntrigger = \"tick\"\n",
        )
        .unwrap();
        let err = match crate::load_config(&child, &mock::registry()) {
            Ok(_) => panic!("a stage without `kind` is an error"),
            Err(e) => e.to_string(),
        };
        let _ = std::fs::remove_dir_all(&d);
        assert_eq!(
            err,
            format!(
                "{}:2: key `stages.b`: missing `kind`; registered plugins: test.kin, test.layer, test.max, test.source",
                child.display()
            )
        );
    }

    #[test]
    fn triggers_index_the_events() {
        let p = plan(
            "[events.e]\non = \"odom\"\n[stages.a]\nkind = \"test.kin\"\ntrigger = \"e\"\n\
             [stages.b]\nkind = \"test.kin\"\ntrigger = \"tcp\"\n[stages.c]\nkind = \"test.kin\"\n",
        )
        .unwrap();
        let trig: Vec<usize> = p.stages.iter().map(|s| s.trigger).collect();
        assert_eq!(trig, [4, 2, 0]);
        assert_eq!(p.events[4].name, "e");
    }
}
