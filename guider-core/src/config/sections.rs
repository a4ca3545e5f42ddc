//! The top-level tables other than the stages: the check that every key is known, the sections
//! registered by plugin families (`[onnx]`) or by the program (`[metrics]`), `[input]`,
//! `[scheduler]` and `[map]`.

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::error::ConfigError;
use crate::params::{self, Range};
use crate::plugin::SectionSpec;
use crate::registry::Registry;

use super::located::Ctx;
use super::{MapSettings, Section};

/// Rejects a top-level key that is neither the core's nor a registered section's.
pub(super) fn check_top_keys(
    cx: &Ctx<'_>,
    top: &toml::Table,
    registry: &Registry,
) -> Result<(), ConfigError> {
    let Some(k) = top.keys().find(|k| {
        !crate::registry::CORE_TABLES.contains(&k.as_str()) && registry.section(k).is_none()
    }) else {
        return Ok(());
    };
    let sections: Vec<String> = registry
        .sections()
        .map(|s| format!("`{}`", s.name))
        .collect();
    let mut expected =
        "`extends`, `scheduler`, `map`, `events`, `defaults`, `stages`, `readout`, `input`"
            .to_string();
    if !sections.is_empty() {
        expected += &format!(" or a plugin section ({})", sections.join(", "));
    }
    Err(cx.err(
        k.clone(),
        format!("unknown top-level key; expected one of {expected}"),
    ))
}

/// The registered sections of a config, their keys checked.
pub(super) struct Sections {
    /// Those that reach plugins (their keys become the plugins' parameters), with their tables,
    /// in name order; only those the file sets.
    pub(super) plugin: Vec<(&'static SectionSpec, toml::Table)>,
    /// Those handed to the program (no plugin), one per registered section, by name.
    pub(super) program: BTreeMap<String, Section>,
}

/// Removes every registered section from `top`, checking its keys.
pub(super) fn take_sections(
    cx: &Ctx<'_>,
    top: &mut toml::Table,
    registry: &Registry,
) -> Result<Sections, ConfigError> {
    let mut out = Sections {
        plugin: Vec::new(),
        program: BTreeMap::new(),
    };
    for spec in registry.sections() {
        let t = match top.remove(spec.name) {
            None if spec.plugins.is_empty() => toml::Table::new(),
            None => continue,
            Some(toml::Value::Table(t)) => {
                check_section_keys(cx, spec, &t)?;
                t
            }
            Some(v) => {
                return Err(cx.err(
                    spec.name,
                    format!("expected a table, found {}", v.type_str()),
                ))
            }
        };
        if spec.plugins.is_empty() {
            let s = Section::located(cx.origins, cx.path, spec.name, t, spec.params);
            out.program.insert(spec.name.to_string(), s);
        } else {
            out.plugin.push((spec, t));
        }
    }
    Ok(out)
}

/// Rejects a key of a section that it does not register.
fn check_section_keys(
    cx: &Ctx<'_>,
    spec: &SectionSpec,
    t: &toml::Table,
) -> Result<(), ConfigError> {
    let Some(k) = t
        .keys()
        .find(|k| !spec.params.iter().any(|p| p.key == k.as_str()))
    else {
        return Ok(());
    };
    let keys: Vec<String> = spec.params.iter().map(|p| format!("`{}`", p.key)).collect();
    Err(cx.err(
        format!("{}.{k}", spec.name),
        format!(
            "unknown key in `[{}]`; expected {}",
            spec.name,
            keys.join(", ")
        ),
    ))
}

/// The `[input]` table, unparsed, with its keys' locations.
pub(super) fn take_input(cx: &Ctx<'_>, top: &mut toml::Table) -> Result<Section, ConfigError> {
    let input = cx.take_table(top, "input", "a table")?;
    Ok(Section::located(cx.origins, cx.path, "input", input, &[]))
}

/// Removes the top-level table `key` and parses it as `T`.
pub(super) fn typed<T: serde::de::DeserializeOwned>(
    cx: &Ctx<'_>,
    top: &mut toml::Table,
    key: &str,
) -> Result<T, ConfigError> {
    let t = cx.take_table(top, key, "a table")?;
    params::parse(&t).map_err(|e| cx.param(key, e))
}

/// The finest base tick accepted (s): 10 kHz, 40 × the paper's 250 Hz. Finer ticks change no
/// equation's answer (each layer's rate is an event period) but cost a timeline row each: a 3 s
/// recording at 10 ns ticks was 3·10⁸ rows and 5.7 GB (issue 17).
pub const MIN_DT_S: f64 = 1e-4;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SchedulerCfg {
    /// Δt (s), in [`MIN_DT_S`, 1].
    #[serde(default = "default_dt")]
    dt: f64,
}
fn default_dt() -> f64 {
    0.004
}

/// The base tick `[scheduler] dt`: (Δt in s as written, Δt in ns).
pub(super) fn scheduler(cx: &Ctx<'_>, top: &mut toml::Table) -> Result<(f64, i64), ConfigError> {
    let sched: SchedulerCfg = typed(cx, top, "scheduler")?;
    Range::new(MIN_DT_S, true, 1.0, true)
        .check("dt", sched.dt)
        .map_err(|e| cx.param("scheduler", e))?;
    let dt_ns = (sched.dt * 1e9).round() as i64;
    if dt_ns < 1 {
        return Err(cx.err("scheduler.dt", "must be at least 1 ns"));
    }
    Ok((sched.dt, dt_ns))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MapCfg {
    #[serde(default = "default_extent")]
    object_max_extent: f64,
}
fn default_extent() -> f64 {
    2.0
}

/// The `[map]` settings.
pub(super) fn map(cx: &Ctx<'_>, top: &mut toml::Table) -> Result<MapSettings, ConfigError> {
    let map: MapCfg = typed(cx, top, "map")?;
    Range::POSITIVE
        .check("object_max_extent", map.object_max_extent)
        .map_err(|e| cx.param("map", e))?;
    Ok(MapSettings {
        object_max_extent: map.object_max_extent,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::mock;

    use mock::with;

    #[test]
    fn an_unknown_top_level_key_lists_the_core_tables_and_the_sections() {
        let reg = mock::registry();
        let e = with("[scheduler]\n[stagez]\n", |cx, top| {
            check_top_keys(cx, top, &reg).unwrap_err()
        });
        assert_eq!(
            e.to_string(),
            "f.toml:2: key `stagez`: unknown top-level key; expected one of `extends`, `scheduler`, \
             `map`, `events`, `defaults`, `stages`, `readout`, `input` or a plugin section \
             (`metrics`, `shared`)"
        );
        let bare = crate::Registry::from_specs([&mock::SOURCE]).unwrap();
        let e = with("x = 1\n", |cx, top| {
            check_top_keys(cx, top, &bare).unwrap_err()
        });
        assert!(e.to_string().ends_with("`readout`, `input`"), "{e}");
        assert!(with("[map]\n[shared]\n", |cx, top| check_top_keys(cx, top, &reg)).is_ok());
    }

    #[test]
    fn sections_are_split_into_plugin_and_program_ones() {
        let reg = mock::registry();
        let s = with("[shared]\ngain = 2.0\n", |cx, top| {
            let s = take_sections(cx, top, &reg).unwrap();
            assert!(top.is_empty(), "taken out of the table");
            s
        });
        assert_eq!(s.plugin.len(), 1);
        assert_eq!(s.plugin[0].0.name, "shared");
        assert_eq!(s.plugin[0].1["gain"].as_float(), Some(2.0));
        // A program section is there even when the file does not set it, empty.
        assert_eq!(s.program.keys().collect::<Vec<_>>(), ["metrics"]);
        assert!(s.program["metrics"].table.is_empty());
        // An unset plugin section is absent.
        let s = with("", |cx, top| take_sections(cx, top, &reg).unwrap());
        assert!(s.plugin.is_empty());
    }

    #[test]
    fn a_section_key_it_does_not_register_is_named() {
        let reg = mock::registry();
        let e = with("[metrics]\nreading = \"first\"\nreadng = 1\n", |cx, top| {
            take_sections(cx, top, &reg).err().unwrap()
        });
        assert_eq!(
            e.to_string(),
            "f.toml:3: key `metrics.readng`: unknown key in `[metrics]`; expected `reading`"
        );
        let e = with("shared = 3\n", |cx, top| {
            take_sections(cx, top, &reg).err().unwrap()
        });
        assert_eq!(
            e.to_string(),
            "f.toml:1: key `shared`: expected a table, found integer"
        );
    }

    #[test]
    fn the_scheduler_tick_is_rounded_to_whole_nanoseconds_and_checked() {
        assert_eq!(
            with("", |cx, top| scheduler(cx, top).unwrap()),
            (0.004, 4_000_000)
        );
        assert_eq!(
            with("[scheduler]\ndt = 0.0333333333333\n", |cx, top| scheduler(
                cx, top
            )
            .unwrap()
            .1),
            33_333_333
        );
        let e = with("[scheduler]\ndt = 2.0\n", |cx, top| {
            scheduler(cx, top).unwrap_err()
        });
        assert_eq!(
            e.to_string(),
            "f.toml:2: key `scheduler.dt`: 2 is outside the valid range [0.0001, 1]"
        );
        // Finer than 10 kHz: refused by the range (see MIN_DT_S).
        let e = with("[scheduler]\ndt = 1e-10\n", |cx, top| {
            scheduler(cx, top).unwrap_err()
        });
        assert_eq!(
            e.to_string(),
            "f.toml:2: key `scheduler.dt`: 0.0000000001 is outside the valid range [0.0001, 1]"
        );
        let e = with("[scheduler]\nd = 1\n", |cx, top| {
            scheduler(cx, top).unwrap_err()
        });
        assert!(
            e.to_string()
                .starts_with("f.toml:2: key `scheduler.d`: unknown key;"),
            "{e}"
        );
    }

    #[test]
    fn the_map_extent_defaults_to_two_metres_and_must_be_positive() {
        let m = with("", |cx, top| map(cx, top).unwrap());
        assert_eq!(m.object_max_extent, 2.0);
        let e = with("[map]\nobject_max_extent = 0.0\n", |cx, top| {
            map(cx, top).unwrap_err()
        });
        assert_eq!(
            e.to_string(),
            "f.toml:2: key `map.object_max_extent`: 0 is outside the valid range (0, inf)"
        );
    }

    #[test]
    fn the_input_section_keeps_its_table_and_locations() {
        let s = with("[input]\nodom = \"/odom\"\n", |cx, top| {
            take_input(cx, top).unwrap()
        });
        assert_eq!(s.table["odom"].as_str(), Some("/odom"));
        assert_eq!(
            s.error("odom", "no such topic").to_string(),
            "f.toml:2: key `input.odom`: no such topic"
        );
        let e = with("input = [1]\n", |cx, top| take_input(cx, top).unwrap_err());
        assert_eq!(
            e.to_string(),
            "f.toml:1: key `input`: expected a table, found array"
        );
    }
}
