//! The vision pipeline as the experiment's obstacle camera.

use image::GrayImage;
use nalgebra::Vector3;
use telesync_core::control::ObstacleObservation;
use telesync_core::sensing::{Gaussian, ObstacleCamera, SceneView};

use crate::{
    detect, Calibration, CameraConfig, ConfigError, Detection, DetectorConfig, RenderConfig,
};

/// The obstacles `detections` show, in the workspace: each centroid through `calibration` (m,
/// x-y) and the radius of the disc of the blob's area, r = √(A/π) pixels times the
/// calibration's metres per pixel along u (m).
pub fn workspace_discs<'a>(
    calibration: &'a Calibration,
    detections: &'a [Detection],
) -> impl Iterator<Item = ([f64; 2], f64)> + 'a {
    let p0 = calibration.to_workspace([0.0, 0.0]);
    let p1 = calibration.to_workspace([1.0, 0.0]);
    let metres_per_pixel = ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt();
    detections.iter().map(move |d| {
        let radius = (d.area as f64 / std::f64::consts::PI).sqrt() * metres_per_pixel;
        (calibration.to_workspace(d.pixel), radius)
    })
}

/// Renders each frame of the true scene and finds the obstacles in it, so that the controller
/// sees them only through binarized images, as in the paper.
pub struct VisionCamera {
    pub render: RenderConfig,
    pub detector: DetectorConfig,
    /// Pixel → workspace calibration used to map the centroids.
    pub calibration: Calibration,
    noise: Gaussian,
    frame: GrayImage,
    /// Frames processed.
    pub frames: u64,
}

impl VisionCamera {
    /// A camera whose calibration is exactly its view; the render settings are checked
    /// ([`RenderConfig::check`]) before the frame is allocated.
    pub fn new(
        render: RenderConfig,
        detector: DetectorConfig,
        seed: u64,
    ) -> Result<Self, ConfigError> {
        render.check()?;
        let frame = GrayImage::new(render.width, render.height);
        Ok(Self {
            calibration: render.view.clone(),
            render,
            detector,
            noise: Gaussian::new(seed),
            frame,
            frames: 0,
        })
    }

    /// The camera a [`CameraConfig`] describes (its `mode` aside), every setting checked.
    pub fn from_config(config: &CameraConfig) -> Result<Self, ConfigError> {
        config.check()?;
        Self::new(config.render()?, config.detector(), config.seed)
    }

    /// The last frame rendered.
    pub fn frame(&self) -> &GrayImage {
        &self.frame
    }
}

impl ObstacleCamera for VisionCamera {
    fn name(&self) -> &str {
        "vision"
    }

    fn capture(
        &mut self,
        scene: &SceneView,
        out: &mut Vec<ObstacleObservation>,
    ) -> Result<(), String> {
        crate::render_scene(scene, &self.render, &mut self.noise, &mut self.frame)
            .map_err(|e| e.to_string())?;
        self.frames += 1;
        out.clear();
        let found = detect(&self.frame, &self.detector).map_err(|e| e.to_string())?;
        for ([x, y], radius) in workspace_discs(&self.calibration, &found) {
            out.push(ObstacleObservation {
                position: Vector3::new(x, y, 0.0),
                radius,
                stamp: scene.time,
            });
        }
        Ok(())
    }
}
