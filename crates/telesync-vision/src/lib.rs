//! telesync's obstacle camera, as in the paper: a white obstacle on a black robot and background,
//! binarized at 10 Hz.
//!
//! - [`detect`]: grayscale frame → threshold (fixed or Otsu) → connected components → blobs
//!   above a minimum area → sub-pixel centroids.
//! - [`Calibration`]: a planar homography pixel → workspace, estimated from four or more point
//!   pairs and stored in TOML.
//! - [`render_scene`]: a simulated camera that draws the true scene into frames.
//! - [`VisionCamera`]: both together, as the experiment's obstacle camera.

mod calibration;
mod camera;
mod detect;
mod error;
mod render;

pub use calibration::{Calibration, PointPair};
pub use camera::VisionCamera;
pub use detect::{detect, load_gray, Detection, DetectorConfig, Threshold};
pub use error::VisionError;
pub use render::{render_scene, RenderConfig};
