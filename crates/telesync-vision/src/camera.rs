//! The vision pipeline as the experiment's obstacle camera.

use image::GrayImage;
use nalgebra::Vector3;
use telesync_core::control::ObstacleObservation;
use telesync_sim::scenario::CameraSection;
use telesync_sim::sensors::{ObstacleCamera, SceneView};
use telesync_sim::stats::Gaussian;

use crate::{detect, Calibration, DetectorConfig, RenderConfig, Threshold};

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
    /// A camera whose calibration is exactly its view.
    pub fn new(render: RenderConfig, detector: DetectorConfig, seed: u64) -> Self {
        let frame = GrayImage::new(render.width, render.height);
        Self {
            calibration: render.view.clone(),
            render,
            detector,
            noise: Gaussian::new(seed),
            frame,
            frames: 0,
        }
    }

    /// The camera a scenario describes.
    pub fn from_scenario(camera: &CameraSection) -> Self {
        let view = Calibration::for_view(
            camera.width_px,
            camera.height_px,
            camera.view_center_m,
            camera.pixels_per_m,
        );
        let render = RenderConfig {
            width: camera.width_px,
            height: camera.height_px,
            view,
            link_level: 40,
            pixel_noise: camera.pixel_noise,
            blur: camera.blur_px,
        };
        let threshold = if camera.threshold < 0 {
            Threshold::Otsu
        } else {
            Threshold::Fixed(camera.threshold as u8)
        };
        Self::new(
            render,
            DetectorConfig {
                threshold,
                min_area: camera.min_area_px,
            },
            camera.seed,
        )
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
        crate::render_scene(scene, &self.render, &mut self.noise, &mut self.frame);
        self.frames += 1;
        out.clear();
        let p0 = self.calibration.to_workspace([0.0, 0.0]);
        let p1 = self.calibration.to_workspace([1.0, 0.0]);
        let metres_per_pixel = ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt();
        for d in detect(&self.frame, &self.detector) {
            let [x, y] = self.calibration.to_workspace(d.pixel);
            let radius = (d.area as f64 / std::f64::consts::PI).sqrt() * metres_per_pixel;
            out.push(ObstacleObservation {
                position: Vector3::new(x, y, 0.0),
                radius,
                stamp: scene.time,
            });
        }
        Ok(())
    }
}
