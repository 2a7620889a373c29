//! The scenario's `[camera]` section as the vision crate's typed settings, and the camera it
//! asks for (telesync-cli has the same mapping in its `run`).

use anyhow::{anyhow, Result};
use telesync_sim::scenario::CameraSection;
use telesync_sim::sensors::{ObstacleCamera, TruePositionCamera};
use telesync_vision::{CameraConfig, CameraMode, Threshold, VisionCamera};

/// The vision crate's settings for `camera`.
pub fn camera_config(camera: &CameraSection) -> CameraConfig {
    CameraConfig {
        mode: if camera.mode == "vision" {
            CameraMode::Vision
        } else {
            CameraMode::TruePosition
        },
        rate_hz: camera.rate_hz,
        latency_s: camera.latency_s,
        noise_m: camera.noise_m,
        width_px: camera.width_px,
        height_px: camera.height_px,
        view_center_m: camera.view_center_m,
        pixels_per_m: camera.pixels_per_m,
        pixel_noise: camera.pixel_noise,
        blur_px: camera.blur_px,
        threshold: u8::try_from(camera.threshold).map_or(Threshold::Otsu, Threshold::Fixed),
        min_area_px: camera.min_area_px,
        seed: camera.seed,
    }
}

/// The simulated camera `camera` asks for: rendered frames through the detection pipeline, or
/// the true positions with noise.
pub fn simulated_camera(camera: &CameraSection) -> Result<Box<dyn ObstacleCamera>> {
    if camera.mode == "vision" {
        let c = VisionCamera::from_config(&camera_config(camera))
            .map_err(|e| anyhow!("the camera settings: {e}"))?;
        Ok(Box::new(c))
    } else {
        Ok(Box::new(TruePositionCamera::new(
            camera.noise_m,
            camera.seed,
        )))
    }
}
