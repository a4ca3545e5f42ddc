//! Errors of the simulator: unreadable or invalid world, task, operator and simulation files, a
//! task that does not fit its world, and a simulated operator that cannot finish.

use guider_render::RenderError;

/// Why a world, task or style could not be loaded, or a trial could not be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The TOML text does not parse into the expected structure (syntax, unknown or missing key,
    /// wrong type); `message` is the parser's, with line and column.
    #[error("{file}: {message}")]
    Parse {
        /// What was being read (`world`, `task`, `operators`, `simulation`).
        file: String,
        /// The parser's message.
        message: String,
    },
    /// A value parses but is out of range or inconsistent; `key` is its dotted path.
    #[error("{file}: `{key}`: {message}")]
    Invalid {
        /// What was being read (`world`, `task`, `operators`, `simulation`).
        file: String,
        /// Dotted path of the offending key, e.g. `regions[2].approach`.
        key: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A task names a region or object its world does not have.
    #[error("task `{task}` does not fit world `{world}`: `{key}`: {message}")]
    TaskWorld {
        /// Task name.
        task: String,
        /// World name.
        world: String,
        /// Dotted path of the task key.
        key: String,
        /// What is missing.
        message: String,
    },
    /// The grid planner found no path (the region is walled off from where the robot is).
    #[error("no path for the robot from ({from_x:.2}, {from_y:.2}) to region `{region}`")]
    NoPath {
        /// Region the robot was heading for.
        region: String,
        /// Start x (m, map frame).
        from_x: f64,
        /// Start y (m, map frame).
        from_y: f64,
    },
    /// The simulated operator did not finish within the time limit (or got stuck).
    #[error("participant {participant}, task `{task}`: {message}")]
    Operator {
        /// Participant index.
        participant: u32,
        /// Task name.
        task: String,
        /// What went wrong.
        message: String,
    },
    /// The renderer refused a camera or scene (a world file with a malformed scene object).
    #[error("render: {0}")]
    Render(#[from] RenderError),
}

impl SimError {
    /// An [`SimError::Invalid`] for `file`.
    pub(crate) fn invalid(file: &str, key: impl Into<String>, message: impl Into<String>) -> Self {
        SimError::Invalid {
            file: file.into(),
            key: key.into(),
            message: message.into(),
        }
    }

    /// The dotted key an invalid-value error names, if any.
    pub fn key(&self) -> Option<&str> {
        match self {
            SimError::Invalid { key, .. } | SimError::TaskWorld { key, .. } => Some(key),
            _ => None,
        }
    }
}

/// Parses TOML into `T`, turning the parser's error into [`SimError::Parse`] for `file`.
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(
    file: &str,
    text: &str,
) -> Result<T, SimError> {
    toml::from_str(text).map_err(|e| SimError::Parse {
        file: file.into(),
        message: e.to_string().trim_end().to_string(),
    })
}

/// Checks a value against a range, naming the key (range checks are positive containment, so NaN
/// fails them).
pub(crate) fn check(
    file: &str,
    key: impl Into<String>,
    v: f64,
    range: guider_core::Range,
) -> Result<(), SimError> {
    if range.contains(v) {
        Ok(())
    } else {
        Err(SimError::invalid(
            file,
            key,
            format!("{v} is outside the valid range {range}"),
        ))
    }
}
