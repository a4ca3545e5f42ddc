//! The evaluation's error: what a command built on it reports as its one-line message.

use std::path::{Path, PathBuf};

use guider_bag::formats::InputError;
use guider_core::{ConfigError, RunError};

/// Why an evaluation step failed; all are the user's to fix (a bad config, a bad trial, an
/// output that cannot be written). `Display` is the complete one-line message.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvalError {
    /// A config error (file and line).
    #[error("{0}")]
    Config(#[from] ConfigError),
    /// A bad input file (file, line when known, what was expected).
    #[error("{0}")]
    Input(#[from] InputError),
    /// The pipeline failed while running.
    #[error("{0}")]
    Run(String),
    /// An output could not be written.
    #[error("{}: cannot write output: {msg}", .0.display(), msg = .1)]
    Output(PathBuf, String),
    /// Something else asked for cannot be done (a bad trial, a missing readout, a bad argument).
    #[error("{0}")]
    Usage(String),
    /// A folder guider wrote whose run did not finish, or an unusable output folder.
    #[error("{0}")]
    OutDir(#[from] guider_bag::output_dir::OutputDirError),
}

impl From<RunError> for EvalError {
    fn from(e: RunError) -> Self {
        EvalError::Run(e.to_string())
    }
}

/// An I/O error on an output file, as an [`EvalError::Output`] naming that file.
pub fn out_err(p: &Path) -> impl Fn(std::io::Error) -> EvalError + '_ {
    move |e| EvalError::Output(p.to_path_buf(), e.to_string())
}

/// A bad input file with no line to point at.
pub fn input_err(file: &Path, msg: impl Into<String>) -> EvalError {
    EvalError::Input(InputError {
        file: file.to_path_buf(),
        line: None,
        msg: msg.into(),
    })
}
