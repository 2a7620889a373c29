//! telesync's obstacle camera, as in the paper: a white obstacle on a black robot and background,
//! binarized at 10 Hz.
//!
//! - [`detect`]: grayscale frame → threshold (fixed or Otsu) → connected components → blobs
//!   above a minimum area → sub-pixel centroids.
//! - [`Calibration`]: a planar homography pixel → workspace, estimated from four or more point
//!   pairs and stored in TOML.
//! - [`render_scene`]: a simulated camera that draws the true scene into frames.
//! - [`VisionCamera`]: both together, as an obstacle camera
//!   ([`telesync_core::sensing::ObstacleCamera`]).
//! - [`CameraConfig`]: a scenario's `[camera]` section, typed and checked against
//!   [`limits`], and the camera it describes ([`CameraConfig::build`]).
//!
//! The crate depends on the numerical core only: a user of detection with a real camera does
//! not pull in the simulator.

mod calibration;
mod camera;
mod config;
mod detect;
mod error;
mod exact;
pub mod limits;
mod render;

pub use calibration::{
    Calibration, CalibrationError, PointPair, MAX_COORDINATE, MAX_FILE_BYTES, MAX_POINT_PAIRS,
};
pub use camera::{workspace_discs, VisionCamera};
pub use config::{CameraConfig, CameraMode, LINK_LEVEL};
pub use detect::{detect, frame_files, load_gray, Detection, DetectorConfig, Threshold};
pub use error::VisionError;
pub use limits::{ConfigError, MAX_BLUR_PX, MAX_IMAGE_SIDE_PX};
pub use render::{render_scene, RenderConfig};
