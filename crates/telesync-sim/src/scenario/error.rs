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
///
/// Shown as `file:line: key: problem` (the key left out where the problem names it).
#[derive(Debug, Clone, PartialEq, Error)]
pub struct ScenarioError {
    pub file: PathBuf,
    pub line: Option<usize>,
    /// The key as a path (`controller.period_s`, `obstacles[0].path[2]`); empty for the file.
    pub key: String,
    pub problem: Problem,
}

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        let names_its_key = matches!(self.problem, Problem::Unavailable(_));
        if !self.key.is_empty() && !names_its_key {
            write!(f, ": {}", self.key)?;
        }
        write!(f, ": {}", self.problem)
    }
}
