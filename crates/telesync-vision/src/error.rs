use std::path::PathBuf;

use thiserror::Error;

use crate::ConfigError;

/// What can go wrong reading frames or calibrations, or setting up a camera.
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
    #[error("{file}: the image is {width} × {height} pixels; at most {max} × {max} are read")]
    ImageTooLarge {
        file: PathBuf,
        width: u32,
        height: u32,
        max: u32,
    },
    #[error("a {width} × {height} frame is too large: at most {max} × {max} pixels")]
    FrameTooLarge { width: u32, height: u32, max: u32 },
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
    #[error(transparent)]
    Config(#[from] ConfigError),
}
