//! Typed errors of the framework. Every user-facing error names the file, the line (when it has
//! one) and the key, and says what was expected; the binary prints it on one line.

use std::fmt;
use std::path::PathBuf;

/// A place in a config file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file.
    pub file: PathBuf,
    /// 1-based line, 0 when unknown.
    pub line: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "{}:{}", self.file.display(), self.line)
        } else {
            write!(f, "{}", self.file.display())
        }
    }
}

/// An error in a pipeline config.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read config: {msg}")]
    Io {
        /// The file.
        file: PathBuf,
        /// What the OS said.
        msg: String,
    },
    /// The file is not valid TOML.
    #[error("{at}: TOML syntax error: {msg}")]
    Syntax {
        /// Where.
        at: Location,
        /// What the parser said.
        msg: String,
    },
    /// `extends` names a file that does not exist (or forms a cycle).
    #[error("{at}: key `extends`: {msg}: {target}")]
    Extends {
        /// The `extends` key.
        at: Location,
        /// The resolved target path.
        target: PathBuf,
        /// What is wrong with it.
        msg: String,
    },
    /// A key is unknown, of the wrong type, out of range, or wired wrongly.
    #[error("{at}: key `{key}`: {msg}")]
    Key {
        /// Where the key (or its table) is.
        at: Location,
        /// Dotted path of the key.
        key: String,
        /// What was expected.
        msg: String,
    },
}

/// An error in one plugin's parameter table, before it is located in a file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("key `{key}`: {msg}")]
pub struct ParamError {
    /// Dotted path of the key inside the stage table (empty for the table itself).
    pub key: String,
    /// What was expected.
    pub msg: String,
}

impl ParamError {
    /// A new parameter error.
    pub fn new(key: impl Into<String>, msg: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            msg: msg.into(),
        }
    }
}

/// An error raised by a stage while it runs or is set up.
#[derive(Debug, Clone, thiserror::Error)]
#[error("stage `{stage}`: {msg}")]
pub struct StageError {
    /// The stage name (filled in by the scheduler).
    pub stage: String,
    /// What went wrong.
    pub msg: String,
}

impl StageError {
    /// A stage error; the scheduler fills in the stage name.
    pub fn msg(msg: impl Into<String>) -> Self {
        Self {
            stage: String::new(),
            msg: msg.into(),
        }
    }
}

/// An error while running a pipeline.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// A stage failed.
    #[error(transparent)]
    Stage(#[from] StageError),
    /// The input streams are unusable.
    #[error("{0}")]
    Input(String),
}
