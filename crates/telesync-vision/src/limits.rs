//! The ranges a camera setting may take, and the error that names a setting outside them.
//!
//! Every size or count a user can type is bounded, so that no setting can exhaust memory or
//! time: a frame is at most [`MAX_IMAGE_SIDE_PX`] on a side, a blur at most [`MAX_BLUR_PX`].

use std::ops::RangeInclusive;

use thiserror::Error;

/// Largest frame side (pixels). 4096 × 4096 × 255 still fits the `u32` sums of imageproc's
/// Otsu level, which overflow beyond 16.8 megapixels.
pub const MAX_IMAGE_SIDE_PX: u32 = 4096;
/// Largest Gaussian blur standard deviation (pixels). imageproc's kernel spans ±2σ, so a frame
/// costs about 8σ operations a pixel: 160 at this bound, a few milliseconds at 640 × 480.
pub const MAX_BLUR_PX: f64 = 20.0;
/// Scale of a view (pixels per metre): from a 4 km wide field to a micrometre pixel.
pub const PIXELS_PER_M: RangeInclusive<f64> = 1.0..=1e6;
/// Workspace coordinates of a view's centre (m).
pub const VIEW_CENTER_M: RangeInclusive<f64> = -1e3..=1e3;
/// Standard deviation of additive pixel noise (grey levels).
pub const PIXEL_NOISE: RangeInclusive<f64> = 0.0..=255.0;
/// Frame rate (Hz).
pub const RATE_HZ: RangeInclusive<f64> = 0.01..=1e3;
/// Delay between a frame's capture and its delivery (s).
pub const LATENCY_S: RangeInclusive<f64> = 0.0..=10.0;
/// Standard deviation of the true-position camera's noise (m).
pub const NOISE_M: RangeInclusive<f64> = 0.0..=1.0;

/// A setting outside its allowed range: the key (as written in a scenario's `[camera]` section),
/// the value given and what was expected.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("`{key}` = {value}: expected {expected}")]
pub struct ConfigError {
    pub key: &'static str,
    pub value: String,
    pub expected: String,
}

/// `value` must be finite and within `range` (`unit` for the message).
pub(crate) fn check_range(
    key: &'static str,
    value: f64,
    range: &RangeInclusive<f64>,
    unit: &str,
) -> Result<(), ConfigError> {
    if value.is_finite() && range.contains(&value) {
        return Ok(());
    }
    Err(ConfigError {
        key,
        value: value.to_string(),
        expected: format!(
            "a finite number in [{}, {}] {unit}",
            range.start(),
            range.end()
        ),
    })
}

/// A frame side must be 1 to [`MAX_IMAGE_SIDE_PX`] pixels.
pub(crate) fn check_side(key: &'static str, value: u32) -> Result<(), ConfigError> {
    if (1..=MAX_IMAGE_SIDE_PX).contains(&value) {
        return Ok(());
    }
    Err(ConfigError {
        key,
        value: value.to_string(),
        expected: format!("1 to {MAX_IMAGE_SIDE_PX} pixels"),
    })
}
