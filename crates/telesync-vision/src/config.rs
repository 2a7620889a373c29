//! A camera's settings as a scenario writes them (its `[camera]` section), checked, and the
//! camera they describe.

use serde::Deserialize;
use telesync_core::sensing::{ObstacleCamera, TruePositionCamera};

use crate::limits::{check_range, LATENCY_S, NOISE_M, RATE_HZ};
use crate::{Calibration, ConfigError, DetectorConfig, RenderConfig, Threshold, VisionCamera};

/// Which camera a run sees the obstacles through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CameraMode {
    /// The obstacles' true centres, with optional Gaussian noise (`noise_m`).
    TruePosition,
    /// Rendered frames through the binarization pipeline, as in the paper.
    Vision,
}

/// Grey level the simulated camera draws the links in: dark, below any sensible threshold.
pub const LINK_LEVEL: u8 = 40;

/// A camera's settings. Read with serde (unknown keys refused); [`CameraConfig::check`] bounds
/// every value and names the key that is out of range.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    pub mode: CameraMode,
    /// Frames per second (Hz).
    pub rate_hz: f64,
    /// Delay from capture to delivery (s).
    pub latency_s: f64,
    /// Standard deviation of the true-position camera's noise on x and y (m).
    pub noise_m: f64,
    /// Frame size (pixels).
    pub width_px: u32,
    pub height_px: u32,
    /// Workspace point at the image centre (m, x-y).
    #[serde(deserialize_with = "crate::exact::numbers")]
    pub view_center_m: [f64; 2],
    /// Scale of the view (pixels per metre).
    pub pixels_per_m: f64,
    /// Standard deviation of additive pixel noise (grey levels).
    pub pixel_noise: f64,
    /// Standard deviation of a Gaussian blur (pixels); 0 for none.
    pub blur_px: f64,
    /// A grey level 0-255, or `"otsu"`.
    pub threshold: Threshold,
    /// Smallest blob kept (pixels).
    pub min_area_px: u32,
    /// Seed of the camera's noise.
    pub seed: u64,
}

impl Default for CameraConfig {
    /// The paper's camera: 640 × 480 at 10 Hz, 640 px/m, centred on the writing area.
    fn default() -> Self {
        Self {
            mode: CameraMode::Vision,
            rate_hz: 10.0,
            latency_s: 0.0,
            noise_m: 0.0,
            width_px: 640,
            height_px: 480,
            view_center_m: [0.0, -0.225],
            pixels_per_m: 640.0,
            pixel_noise: 0.0,
            blur_px: 0.0,
            threshold: Threshold::Fixed(128),
            min_area_px: 20,
            seed: 2,
        }
    }
}

impl CameraConfig {
    /// Every setting within its range (see [`crate::limits`]), whatever the mode.
    pub fn check(&self) -> Result<(), ConfigError> {
        check_range("rate_hz", self.rate_hz, &RATE_HZ, "Hz")?;
        check_range("latency_s", self.latency_s, &LATENCY_S, "s")?;
        check_range("noise_m", self.noise_m, &NOISE_M, "m")?;
        self.render()?.check()
    }

    /// The simulated camera's view (a calibration), from the size, centre and scale.
    pub fn view(&self) -> Result<Calibration, ConfigError> {
        Calibration::for_view(
            self.width_px,
            self.height_px,
            self.view_center_m,
            self.pixels_per_m,
        )
    }

    /// Rendering settings of the simulated camera.
    pub fn render(&self) -> Result<RenderConfig, ConfigError> {
        Ok(RenderConfig {
            width: self.width_px,
            height: self.height_px,
            view: self.view()?,
            link_level: LINK_LEVEL,
            pixel_noise: self.pixel_noise,
            blur: self.blur_px,
        })
    }

    /// Detector settings.
    pub fn detector(&self) -> DetectorConfig {
        DetectorConfig {
            threshold: self.threshold,
            min_area: self.min_area_px,
        }
    }

    /// The camera `mode` asks for, once every setting is checked.
    pub fn build(&self) -> Result<Box<dyn ObstacleCamera + Send>, ConfigError> {
        self.check()?;
        Ok(match self.mode {
            CameraMode::TruePosition => Box::new(TruePositionCamera::new(self.noise_m, self.seed)),
            CameraMode::Vision => Box::new(VisionCamera::from_config(self)?),
        })
    }
}
