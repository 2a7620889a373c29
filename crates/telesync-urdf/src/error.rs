//! What can go wrong reading a URDF, each error naming the file and, where known, the line;
//! and the warnings a load that succeeded carries.

use std::path::PathBuf;

use telesync_core::ModelError;
use thiserror::Error;

/// A URDF that could not be turned into a model.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum UrdfError {
    #[error("{file}: cannot read the file: {source}")]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
    #[error("{file}: {bytes} bytes; a URDF may have at most {limit} bytes")]
    TooLarge {
        file: PathBuf,
        bytes: u64,
        limit: u64,
    },
    #[error("{file}:{line}:{column}: malformed XML: {message}")]
    Xml {
        file: PathBuf,
        line: u32,
        column: u32,
        message: String,
    },
    #[error(
        "{file}:{line}: <{element}> is nested deeper than {limit} elements, the bound for a URDF"
    )]
    TooDeep {
        file: PathBuf,
        line: u32,
        element: String,
        limit: usize,
    },
    #[error("{file}: not a valid URDF: {message}")]
    Urdf { file: PathBuf, message: String },
    #[error("{file}: no link named `{link}` (the {role} link); links are: {available}")]
    MissingLink {
        file: PathBuf,
        link: String,
        role: &'static str,
        available: String,
    },
    #[error("{file}:{line}: {message}")]
    Chain {
        file: PathBuf,
        line: u32,
        message: String,
    },
    #[error("{file}:{line}: <{element}>: {message}")]
    Element {
        file: PathBuf,
        line: u32,
        element: String,
        message: String,
    },
    #[error("{file}:{line}: <{element} {attribute}=\"{value}\">: expected {expected}")]
    BadAttribute {
        file: PathBuf,
        line: u32,
        element: String,
        attribute: String,
        value: String,
        expected: &'static str,
    },
    #[error("{file}:{line}: <{element}> has no `{attribute}` attribute; expected {expected}")]
    MissingAttribute {
        file: PathBuf,
        line: u32,
        element: String,
        attribute: String,
        expected: &'static str,
    },
    #[error("{file}:{line}: a second {kind} named `{name}`; the first is at line {first_line}")]
    Duplicate {
        file: PathBuf,
        line: u32,
        first_line: u32,
        kind: &'static str,
        name: String,
    },
    #[error("{file}:{line}: {source}")]
    Model {
        file: PathBuf,
        line: u32,
        source: ModelError,
    },
}

/// Something a URDF says that telesync loads but does not use as written.
#[derive(Debug, Clone, PartialEq)]
pub struct Warning {
    pub file: PathBuf,
    pub line: u32,
    /// The link or joint the warning is about, if any.
    pub subject: Option<String>,
    pub message: String,
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}: {}", self.file.display(), self.line, self.message)
    }
}
