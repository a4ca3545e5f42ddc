//! The outer phase of loading: read a file, locate each of its keys, expand or refuse its sweeps,
//! and merge the `extends` chain table by table (arrays and scalars replaced whole, tables merged
//! key by key), keeping for every key the file and line it came from.

use std::path::{Path, PathBuf};

use crate::error::{ConfigError, Location};

use super::located::Origins;

/// A merged config: the table and where each of its keys was set.
pub(super) struct Loaded {
    pub(super) table: toml::Table,
    pub(super) origins: Origins,
}

/// The 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Reads a file and merges its `extends` chain; `stack` holds the files being read (a cycle is
/// an error).
pub(super) fn load_chain(path: &Path, stack: &mut Vec<PathBuf>) -> Result<Loaded, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        file: path.to_path_buf(),
        msg: e.to_string(),
    })?;
    load_text(&text, path, stack)
}

/// [`load_chain`] for text held in memory, named `path`; a sweep is an error here.
pub(super) fn load_text(
    text: &str,
    path: &Path,
    stack: &mut Vec<PathBuf>,
) -> Result<Loaded, ConfigError> {
    let parsed = parse_file(text, path)?;
    if let Some(s) = parsed.sweeps.first() {
        return Err(ConfigError::Key {
            at: s.at.clone(),
            key: s.key.clone(),
            msg: "a `{ sweep = [...] }` is expanded by `guider ablate` only (in the variant file it is given); write one value here".into(),
        });
    }
    resolve_extends(parsed.table, parsed.origins, path, stack)
}

/// The most variants one variant file may expand into.
const MAX_VARIANTS: usize = 10_000;

/// Expands a variant file (see [`super::load_variants`]) and hands each variant, merged over its
/// `extends`, to `each` in order with its name: the file's stem, then `:key=value` per swept key.
/// Stops at the first error, of the expansion or of `each`.
pub(super) fn for_each_variant(
    path: &Path,
    mut each: impl FnMut(String, Loaded) -> Result<(), ConfigError>,
) -> Result<(), ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        file: path.to_path_buf(),
        msg: e.to_string(),
    })?;
    let parsed = parse_file(&text, path)?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let n: usize = parsed.sweeps.iter().map(|s| s.values.len()).product();
    if n > MAX_VARIANTS {
        return Err(ConfigError::Key {
            at: parsed.sweeps[0].at.clone(),
            key: parsed.sweeps[0].key.clone(),
            msg: format!("the sweeps of this file expand into {n} variants; at most 10 000"),
        });
    }
    for k in 0..n {
        let (table, parts) = variant_table(&parsed, k);
        let loaded = resolve_extends(table, parsed.origins.clone(), path, &mut Vec::new())?;
        let name = if parts.is_empty() {
            stem.clone()
        } else {
            format!("{stem}:{}", parts.join(","))
        };
        each(name, loaded)?;
    }
    Ok(())
}

/// Variant `k` of a parsed file (mixed radix over the sweeps, the last swept key varying
/// fastest): its table and its `key=value` name parts.
fn variant_table(parsed: &Parsed, k: usize) -> (toml::Table, Vec<String>) {
    let mut table = parsed.table.clone();
    let mut rest = k;
    let mut picks = vec![0; parsed.sweeps.len()];
    for (i, s) in parsed.sweeps.iter().enumerate().rev() {
        picks[i] = rest % s.values.len();
        rest /= s.values.len();
    }
    let mut parts = Vec::new();
    for (s, &j) in parsed.sweeps.iter().zip(&picks) {
        let v = s.values[j].clone();
        parts.push(format!("{}={}", s.key, v));
        set_dotted(&mut table, &s.key, v);
    }
    (table, parts)
}

/// A swept key of a variant file: `key = { sweep = [v1, v2, ...] }`.
#[derive(Debug, Clone)]
struct Sweep {
    /// Dotted key (`stages.synergy.r_syn`).
    key: String,
    /// Where it is written.
    at: Location,
    /// The values, in file order.
    values: Vec<toml::Value>,
}

/// One file as parsed: its own table (before `extends`), the position of every key, its sweeps.
struct Parsed {
    table: toml::Table,
    origins: Origins,
    sweeps: Vec<Sweep>,
}

/// Parses one file: its table, the position of each key and its sweeps (in file order).
fn parse_file(text: &str, path: &Path) -> Result<Parsed, ConfigError> {
    let at = |offset: usize| Location {
        file: path.to_path_buf(),
        line: line_of(text, offset),
    };
    let doc = toml::de::DeTable::parse(text).map_err(|e| ConfigError::Syntax {
        at: at(e.span().map_or(0, |s| s.start)),
        msg: e.message().to_string(),
    })?;
    let table: toml::Table = toml::from_str(text).map_err(|e| ConfigError::Syntax {
        at: at(e.span().map_or(0, |s| s.start)),
        msg: e.message().to_string(),
    })?;
    let mut origins = Origins::new();
    index_origins(doc.get_ref(), "", &at, &mut origins);
    let mut sweeps = Vec::new();
    find_sweeps(&table, "", &origins, path, &mut sweeps)?;
    // File order, so that variant names follow the file.
    sweeps.sort_by_key(|s| s.at.line);
    Ok(Parsed {
        table,
        origins,
        sweeps,
    })
}

/// Collects every `{ sweep = [...] }` value of a table, rejecting malformed ones.
fn find_sweeps(
    t: &toml::Table,
    prefix: &str,
    origins: &Origins,
    path: &Path,
    out: &mut Vec<Sweep>,
) -> Result<(), ConfigError> {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let toml::Value::Table(inner) = v else {
            continue;
        };
        let at = || {
            origins.get(&key).cloned().unwrap_or(Location {
                file: path.to_path_buf(),
                line: 0,
            })
        };
        match inner.get("sweep") {
            None => find_sweeps(inner, &key, origins, path, out)?,
            Some(values) => {
                let err = |msg: &str| ConfigError::Key {
                    at: at(),
                    key: format!("{key}.sweep"),
                    msg: msg.into(),
                };
                if inner.len() != 1 {
                    return Err(err("a swept key holds only `sweep = [values]`"));
                }
                let toml::Value::Array(values) = values else {
                    return Err(err("expected an array of the values to sweep"));
                };
                if values.is_empty() {
                    return Err(err("expected at least one value to sweep"));
                }
                out.push(Sweep {
                    key: key.clone(),
                    at: at(),
                    values: values.clone(),
                });
            }
        }
    }
    Ok(())
}

/// Sets a dotted key of a table (every part but the last names an existing table).
fn set_dotted(t: &mut toml::Table, key: &str, v: toml::Value) {
    match key.split_once('.') {
        None => {
            t.insert(key.to_string(), v);
        }
        Some((head, rest)) => {
            if let Some(toml::Value::Table(inner)) = t.get_mut(head) {
                set_dotted(inner, rest, v);
            }
        }
    }
}

/// Merges the file that `table`'s `extends` names (recursively) under `table`.
fn resolve_extends(
    mut table: toml::Table,
    mut origins: Origins,
    path: &Path,
    stack: &mut Vec<PathBuf>,
) -> Result<Loaded, ConfigError> {
    let at = |_: usize| Location {
        file: path.to_path_buf(),
        line: 0,
    };
    let Some(ext) = table.remove("extends") else {
        return Ok(Loaded { table, origins });
    };
    let ext_at = origins.get("extends").cloned().unwrap_or(at(0));
    let Some(target) = ext.as_str() else {
        return Err(ConfigError::Key {
            at: ext_at,
            key: "extends".into(),
            msg: format!("expected a path string, found {}", ext.type_str()),
        });
    };
    let base_path = path.parent().unwrap_or(Path::new("")).join(target);
    if !base_path.is_file() {
        let msg = if base_path.is_dir() {
            "is a directory, not a config file"
        } else {
            "no such file"
        };
        return Err(ConfigError::Extends {
            at: ext_at,
            target: base_path,
            msg: msg.into(),
        });
    }
    let canon = base_path.canonicalize().unwrap_or(base_path.clone());
    if stack.contains(&canon) {
        return Err(ConfigError::Extends {
            at: ext_at,
            target: base_path,
            msg: "extends cycle".into(),
        });
    }
    if let Ok(me) = path.canonicalize() {
        stack.push(me);
    }
    stack.push(canon);
    let mut base = load_chain(&base_path, stack)?;
    stack.pop();
    drop_swapped_plugin_keys(&mut base, &table);
    merge(&mut base.table, table);
    origins.remove("extends");
    base.origins.extend(origins);
    Ok(base)
}

/// Records where every key of a parsed document (recursively, dotted) is written.
fn index_origins(
    t: &toml::de::DeTable<'_>,
    prefix: &str,
    at: &dyn Fn(usize) -> Location,
    out: &mut Origins,
) {
    for (k, v) in t.iter() {
        let path = if prefix.is_empty() {
            k.get_ref().to_string()
        } else {
            format!("{prefix}.{}", k.get_ref())
        };
        out.insert(path.clone(), at(k.span().start));
        if let toml::de::DeValue::Table(inner) = v.get_ref() {
            index_origins(inner, &path, at, out);
        }
    }
}

/// A stage whose `kind` a file changes is another plugin: the base's plugin keys (everything but
/// `trigger`, `inputs` and `enabled`) would not fit it, so they are dropped before the merge.
fn drop_swapped_plugin_keys(base: &mut Loaded, over: &toml::Table) {
    let (Some(toml::Value::Table(over_st)), Some(toml::Value::Table(base_st))) =
        (over.get("stages"), base.table.get_mut("stages"))
    else {
        return;
    };
    for (name, v) in over_st {
        let (Some(toml::Value::Table(o)), Some(toml::Value::Table(b))) =
            (Some(v), base_st.get_mut(name))
        else {
            continue;
        };
        let (Some(ok), Some(bk)) = (o.get("kind"), b.get("kind")) else {
            continue;
        };
        if ok == bk {
            continue;
        }
        let plugin_keys: Vec<String> = b
            .keys()
            .filter(|k| !["trigger", "inputs", "enabled"].contains(&k.as_str()))
            .cloned()
            .collect();
        for k in plugin_keys {
            b.remove(&k);
            let dotted = format!("stages.{name}.{k}");
            base.origins
                .retain(|o, _| o != &dotted && !o.starts_with(&format!("{dotted}.")));
        }
    }
}

/// Merges `over` into `base`: tables key by key, everything else (arrays included) replaced whole,
/// except that `key = { append = [...] }` extends the base's array `key` (so that a variant adds
/// one stage to a list of inputs, `feasibility = { append = ["min_width"] }`, without repeating
/// the list); with no base array it is that array.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Array(b)), toml::Value::Table(o)) if is_append(&o) => {
                if let Some((_, toml::Value::Array(more))) = o.into_iter().next() {
                    b.extend(more);
                }
            }
            (None, toml::Value::Table(o)) if is_append(&o) => {
                if let Some((_, more)) = o.into_iter().next() {
                    base.insert(k, more);
                }
            }
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

/// Whether a table is exactly `{ append = [...] }`.
fn is_append(t: &toml::Table) -> bool {
    t.len() == 1 && matches!(t.get("append"), Some(toml::Value::Array(_)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn append_extends_an_inherited_array_and_nothing_else() {
        let t = |s: &str| -> toml::Table { toml::from_str(s).unwrap() };
        let mut base = t("a = [1, 2]\nb = [1]\n[s]\nc = [\"x\"]\n");
        merge(
            &mut base,
            t("a = { append = [3] }\nb = [9]\nd = { append = [4] }\n[s]\nc = { append = [\"y\"] }\n"),
        );
        assert_eq!(
            base,
            t("a = [1, 2, 3]\nb = [9]\nd = [4]\n[s]\nc = [\"x\", \"y\"]\n")
        );
        // A table with other keys besides `append` is an ordinary table: it replaces the array.
        let mut base = t("a = [1]\n");
        merge(&mut base, t("a = { append = [2], x = 1 }\n"));
        assert_eq!(base, t("a = { append = [2], x = 1 }\n"));
    }

    /// A fresh folder under the system's temporary one, for files that `extends` reads.
    fn folder(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("guider-core-load-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn tables_merge_key_by_key_and_arrays_are_replaced_whole() {
        let mut base = table("a = 1\nl = [1, 2, 3]\n[t]\nx = 1\ny = 2\n[t.u]\nz = 3\n");
        merge(
            &mut base,
            table("l = [9]\n[t]\ny = 20\nw = 4\n[t.u]\nq = 5\n"),
        );
        assert_eq!(
            base,
            table("a = 1\nl = [9]\n[t]\nx = 1\ny = 20\nw = 4\n[t.u]\nz = 3\nq = 5\n")
        );
    }

    #[test]
    fn every_key_keeps_the_line_of_the_file_that_set_it_last() {
        let d = folder("origins");
        std::fs::write(
            d.join("base.toml"),
            "[stages.s]\nkind = \"a\"\nr = 1.0\nq = 2.0\n",
        )
        .unwrap();
        let child = d.join("child.toml");
        std::fs::write(&child, "extends = \"base.toml\"\n\n[stages.s]\nr = 3.0\n").unwrap();
        let l = load_chain(&child, &mut Vec::new()).unwrap();
        assert_eq!(l.table["stages"]["s"]["r"].as_float(), Some(3.0));
        assert_eq!(l.table["stages"]["s"]["q"].as_float(), Some(2.0));
        assert!(!l.table.contains_key("extends"));
        let at = |k: &str| l.origins[k].to_string();
        assert_eq!(at("stages.s.r"), format!("{}:4", child.display()));
        assert_eq!(
            at("stages.s.q"),
            format!("{}:4", d.join("base.toml").display())
        );
        assert!(!l.origins.contains_key("extends"));
    }

    #[test]
    fn a_new_kind_drops_the_base_plugin_keys_but_keeps_the_wiring() {
        let d = folder("kind");
        std::fs::write(
            d.join("base.toml"),
            "[stages.s]\nkind = \"a\"\ntrigger = \"odom\"\ninputs = { x = \"y\" }\nr = 1.0\n\
             [stages.t]\nkind = \"a\"\nr = 1.0\n",
        )
        .unwrap();
        let child = d.join("child.toml");
        std::fs::write(
            &child,
            "extends = \"base.toml\"\n[stages.s]\nkind = \"b\"\nk = 2\n[stages.t]\nkind = \"a\"\n",
        )
        .unwrap();
        let l = load_chain(&child, &mut Vec::new()).unwrap();
        assert_eq!(
            l.table["stages"]["s"],
            toml::Value::Table(table(
                "kind = \"b\"\ntrigger = \"odom\"\ninputs = { x = \"y\" }\nk = 2\n"
            ))
        );
        assert!(!l.origins.contains_key("stages.s.r"));
        // The same kind restated keeps the base's keys.
        assert_eq!(l.table["stages"]["t"]["r"].as_float(), Some(1.0));
    }

    #[test]
    fn a_missing_cyclic_or_mistyped_extends_is_named() {
        let d = folder("extends");
        let a = d.join("a.toml");
        std::fs::write(&a, "extends = \"b.toml\"\n").unwrap();
        std::fs::write(d.join("b.toml"), "\nextends = \"a.toml\"\n").unwrap();
        let e = load_chain(&a, &mut Vec::new()).err().unwrap().to_string();
        assert_eq!(
            e,
            format!(
                "{}:2: key `extends`: extends cycle: {}",
                d.join("b.toml").display(),
                d.join("a.toml").display()
            )
        );
        let e = load_text("extends = \"nope.toml\"\n", &a, &mut Vec::new())
            .err()
            .unwrap()
            .to_string();
        assert_eq!(
            e,
            format!(
                "{}:1: key `extends`: no such file: {}",
                a.display(),
                d.join("nope.toml").display()
            )
        );
        let e = load_text("extends = 3\n", &a, &mut Vec::new())
            .err()
            .unwrap();
        assert_eq!(
            e.to_string(),
            format!(
                "{}:1: key `extends`: expected a path string, found integer",
                a.display()
            )
        );
        let e = load_chain(&d.join("gone.toml"), &mut Vec::new())
            .err()
            .unwrap();
        assert!(matches!(e, ConfigError::Io { .. }), "{e}");
    }

    #[test]
    fn a_syntax_error_and_a_sweep_outside_a_variant_file_are_located() {
        let p = Path::new("f.toml");
        let e = load_text("a = 1\nb = \n", p, &mut Vec::new())
            .err()
            .unwrap();
        assert!(
            e.to_string().starts_with("f.toml:2: TOML syntax error:"),
            "{e}"
        );
        let e = load_text("[s]\nr = { sweep = [1, 2] }\n", p, &mut Vec::new())
            .err()
            .unwrap();
        assert_eq!(
            e.to_string(),
            "f.toml:2: key `s.r`: a `{ sweep = [...] }` is expanded by `guider ablate` only (in the variant file it is given); write one value here"
        );
    }

    #[test]
    fn variants_expand_in_file_order_the_last_sweep_fastest() {
        let d = folder("variants");
        let f = d.join("v.toml");
        std::fs::write(
            &f,
            "[s]\nb = { sweep = [1, 2] }\nfixed = 0\na = { sweep = [\"x\", \"y\", \"z\"] }\n",
        )
        .unwrap();
        let mut seen = Vec::new();
        for_each_variant(&f, |name, l| {
            seen.push((
                name,
                l.table["s"]["a"].clone(),
                l.table["s"]["fixed"].clone(),
            ));
            Ok(())
        })
        .unwrap();
        let names: Vec<&str> = seen.iter().map(|s| s.0.as_str()).collect();
        assert_eq!(
            names,
            [
                "v:s.b=1,s.a=\"x\"",
                "v:s.b=1,s.a=\"y\"",
                "v:s.b=1,s.a=\"z\"",
                "v:s.b=2,s.a=\"x\"",
                "v:s.b=2,s.a=\"y\"",
                "v:s.b=2,s.a=\"z\""
            ]
        );
        assert_eq!(seen[4].1.as_str(), Some("y"));
        assert_eq!(seen[4].2.as_integer(), Some(0));
        // Without sweeps: one variant named after the file.
        std::fs::write(&f, "[s]\nb = 1\n").unwrap();
        let mut names = Vec::new();
        for_each_variant(&f, |n, _| {
            names.push(n);
            Ok(())
        })
        .unwrap();
        assert_eq!(names, ["v"]);
    }

    #[test]
    fn malformed_or_huge_sweeps_are_named() {
        let d = folder("sweeps");
        let f = d.join("v.toml");
        let err = |text: &str| {
            std::fs::write(&f, text).unwrap();
            for_each_variant(&f, |_, _| Ok(()))
                .err()
                .unwrap()
                .to_string()
        };
        let at = f.display().to_string();
        assert_eq!(
            err("[s]\nr = { sweep = [] }\n"),
            format!("{at}:2: key `s.r.sweep`: expected at least one value to sweep")
        );
        assert_eq!(
            err("[s]\nr = { sweep = 1 }\n"),
            format!("{at}:2: key `s.r.sweep`: expected an array of the values to sweep")
        );
        assert_eq!(
            err("[s]\nr = { sweep = [1], x = 2 }\n"),
            format!("{at}:2: key `s.r.sweep`: a swept key holds only `sweep = [values]`")
        );
        let hundred: Vec<String> = (0..101).map(|i| i.to_string()).collect();
        let list = hundred.join(", ");
        assert_eq!(
            err(&format!("a = {{ sweep = [{list}] }}\nb = {{ sweep = [{list}] }}\n")),
            format!("{at}:1: key `a`: the sweeps of this file expand into 10201 variants; at most 10 000")
        );
    }
}
