//! Plugin parameters: their registered description, typed parsing with error paths, and range
//! checks written as positive containment (so that NaN fails them).

use serde::de::DeserializeOwned;
use std::fmt;

use crate::error::ParamError;

/// One parameter of a plugin, as listed by `guider plugins` and `docs/config.md`.
#[derive(Debug, Clone, Copy)]
pub struct ParamSpec {
    /// TOML key.
    pub key: &'static str,
    /// Paper symbol (e.g. `γ_decay`), or `-` when the paper names none.
    pub symbol: &'static str,
    /// Unit (`m`, `s`, `1` for dimensionless; `path` for a file path, which the loader resolves
    /// against the folder of the config file that set it).
    pub unit: &'static str,
    /// Default, as a TOML literal; `(…)` (a parenthesised note) for an optional key whose
    /// default is to leave it out.
    pub default: &'static str,
    /// Valid range or set of values.
    pub range: &'static str,
    /// One-line meaning.
    pub doc: &'static str,
}

/// A real interval, e.g. `(0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    lo: f64,
    lo_closed: bool,
    hi: f64,
    hi_closed: bool,
}

impl Range {
    /// `(0, 1]`: a decay or retention factor.
    pub const UNIT_OPEN_CLOSED: Range = Range::new(0.0, false, 1.0, true);
    /// `[0, 1]`: a probability or belief value.
    pub const UNIT: Range = Range::new(0.0, true, 1.0, true);
    /// `(0, inf)`: a strictly positive length, time or rate.
    pub const POSITIVE: Range = Range::new(0.0, false, f64::INFINITY, false);
    /// `[0, inf)`: a non-negative quantity.
    pub const NON_NEGATIVE: Range = Range::new(0.0, true, f64::INFINITY, false);

    /// An interval with the given bounds and closedness.
    pub const fn new(lo: f64, lo_closed: bool, hi: f64, hi_closed: bool) -> Self {
        Self {
            lo,
            lo_closed,
            hi,
            hi_closed,
        }
    }

    /// Whether `v` lies in the interval (false for NaN).
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_closed {
            v >= self.lo
        } else {
            v > self.lo
        };
        let below = if self.hi_closed {
            v <= self.hi
        } else {
            v < self.hi
        };
        above && below
    }

    /// Checks `v`, naming `key` and this range on failure.
    pub fn check(&self, key: &str, v: f64) -> Result<(), ParamError> {
        if self.contains(v) {
            Ok(())
        } else {
            Err(ParamError::new(
                key,
                format!("{v} is outside the valid range {self}"),
            ))
        }
    }
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let l = if self.lo_closed { '[' } else { '(' };
        let r = if self.hi_closed { ']' } else { ')' };
        let hi = if self.hi.is_infinite() {
            "inf".to_string()
        } else {
            self.hi.to_string()
        };
        write!(f, "{l}{}, {hi}{r}", self.lo)
    }
}

/// Parses a plugin's typed config from its TOML table (the stage table without the framework keys
/// `kind`, `enabled`, `trigger`, `inputs`). Errors carry the dotted path of the offending key.
pub fn parse<C: DeserializeOwned>(table: &toml::Table) -> Result<C, ParamError> {
    let value = toml::Value::Table(table.clone());
    serde_path_to_error::deserialize::<_, C>(value).map_err(|e| {
        let mut key = e.path().to_string();
        if key == "." {
            key.clear();
        }
        let msg = e
            .inner()
            .to_string()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        // serde reports an unknown field at the level of its table: name the field itself.
        if let Some(rest) = msg.strip_prefix("unknown field `") {
            if let Some(end) = rest.find('`') {
                let field = &rest[..end];
                if !(key == field || key.ends_with(&format!(".{field}"))) {
                    key = if key.is_empty() {
                        field.to_string()
                    } else {
                        format!("{key}.{field}")
                    };
                }
                let expected = rest[end + 1..].trim_start_matches(", ");
                return ParamError::new(key, format!("unknown key; {expected}"));
            }
        }
        ParamError::new(key, msg)
    })
}

/// Checks that a list has the given length.
pub fn check_len(key: &str, len: usize, expected: usize) -> Result<(), ParamError> {
    if len == expected {
        Ok(())
    } else {
        Err(ParamError::new(
            key,
            format!("expected {expected} values, found {len}"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize, PartialEq)]
    #[serde(deny_unknown_fields)]
    struct Demo {
        #[serde(default)]
        radius: f64,
        #[serde(default)]
        taus: Vec<f64>,
    }

    #[test]
    fn range_rejects_nan_and_bounds() {
        let r = Range::UNIT_OPEN_CLOSED;
        assert!(r.contains(1.0) && r.contains(0.5));
        assert!(!r.contains(0.0) && !r.contains(f64::NAN) && !r.contains(1.0001));
        assert_eq!(r.to_string(), "(0, 1]");
        assert_eq!(Range::NON_NEGATIVE.to_string(), "[0, inf)");
        let e = Range::NON_NEGATIVE.check("r_infl", -0.5).unwrap_err();
        assert_eq!(e.key, "r_infl");
        assert!(e.msg.contains("[0, inf)"), "{}", e.msg);
    }

    #[test]
    fn unknown_and_mistyped_keys_are_named() {
        let t: toml::Table = toml::from_str("radus = 1.0").unwrap();
        let e = parse::<Demo>(&t).unwrap_err();
        assert_eq!(e.key, "radus");
        assert!(e.msg.contains("radius"), "{}", e.msg);
        let t: toml::Table = toml::from_str("taus = [1.0, \"x\"]").unwrap();
        let e = parse::<Demo>(&t).unwrap_err();
        assert_eq!(e.key, "taus[1]");
        let t: toml::Table = toml::from_str("radius = \"far\"").unwrap();
        let e = parse::<Demo>(&t).unwrap_err();
        assert_eq!(e.key, "radius");
        assert!(e.msg.contains("f64"), "{}", e.msg);
    }
}
