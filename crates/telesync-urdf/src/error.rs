//! What can go wrong reading a URDF, each error naming the file and, where known, the line.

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
    #[error("{file}:{line}:{column}: malformed XML: {message}")]
    Xml {
        file: PathBuf,
        line: u32,
        column: u32,
        message: String,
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
    #[error("{file}:{line}: {source}")]
    Model {
        file: PathBuf,
        line: u32,
        source: ModelError,
    },
}
