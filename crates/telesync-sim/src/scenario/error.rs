//! A scenario that cannot run: the file, the line, the key, and what is wrong with it.

use std::path::PathBuf;

use thiserror::Error;

/// What is wrong with one value of a scenario.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Problem {
    /// The TOML reader's error (syntax, an unknown key, a value of the wrong type or length).
    #[error("{0}")]
    Syntax(String),
    /// A value outside the range a run allows.
    #[error("{value} is out of range: {allowed}")]
    OutOfRange { value: String, allowed: String },
    /// A list of the wrong length.
    #[error("has {given} values; expected {expected}")]
    WrongLength { given: usize, expected: String },
    /// Values that are each valid but make a run that cannot work.
    #[error("{0}")]
    Infeasible(String),
    /// A method this build cannot run.
    #[error("method `{0}` is not available in this build")]
    Unavailable(&'static str),
    /// Anything else (an unreadable file, a URDF error, a character the font lacks).
    #[error("{0}")]
    Invalid(String),
}

/// A scenario that cannot run, with the file and, where known, the line and the key.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{}{}: {}{problem}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default(), if key.is_empty() { String::new() } else { format!("{key}: ") })]
pub struct ScenarioError {
    pub file: PathBuf,
    pub line: Option<usize>,
    /// The key as a path (`controller.period_s`, `obstacles[0].path[2]`); empty for the file.
    pub key: String,
    pub problem: Problem,
}
