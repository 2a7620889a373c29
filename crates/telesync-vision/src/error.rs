use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong reading frames or calibrations.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum VisionError {
    #[error("{file}: cannot read the image: {message}")]
    Image { file: PathBuf, message: String },
    #[error("{file}: the image is empty ({width} × {height} pixels)")]
    EmptyImage {
        file: PathBuf,
        width: u32,
        height: u32,
    },
    #[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Calibration {
        file: PathBuf,
        line: Option<usize>,
        message: String,
    },
    #[error("{path}: no PNG or JPEG frames in this folder")]
    NoFrames { path: PathBuf },
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
}
