//! The simulated camera a scenario asks for: rendered frames through the detection pipeline
//! (`mode = "vision"`), or the true positions with noise.

use anyhow::Result;
use telesync_sim::scenario::CameraSection;
use telesync_sim::sensors::{ObstacleCamera, TruePositionCamera};
use telesync_vision::VisionCamera;

/// The camera of the scenario's `[camera]` section.
pub fn simulated_camera(camera: &CameraSection) -> Result<Box<dyn ObstacleCamera>> {
    if camera.mode == "vision" {
        Ok(Box::new(VisionCamera::from_scenario(camera)))
    } else {
        Ok(Box::new(TruePositionCamera::new(
            camera.noise_m,
            camera.seed,
        )))
    }
}
