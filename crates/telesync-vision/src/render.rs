//! A simulated camera: the true scene drawn into a grayscale frame.

use image::GrayImage;
use telesync_core::sensing::{Gaussian, SceneView};

use crate::limits::{check_range, check_side, MAX_BLUR_PX, PIXEL_NOISE};
use crate::{Calibration, ConfigError};

/// Rendering settings: frame size, the view, grey levels, noise and blur.
#[derive(Debug, Clone)]
pub struct RenderConfig {
    pub width: u32,
    pub height: u32,
    /// Maps workspace points to pixels.
    pub view: Calibration,
    /// Grey level of the links (dark, below any sensible threshold).
    pub link_level: u8,
    /// Standard deviation of additive Gaussian pixel noise (grey levels).
    pub pixel_noise: f64,
    /// Standard deviation of a Gaussian blur (pixels); 0 for none.
    pub blur: f64,
}

impl RenderConfig {
    /// Frame sides 1 to [`crate::MAX_IMAGE_SIDE_PX`], noise within
    /// [`crate::limits::PIXEL_NOISE`] grey levels, blur 0 to [`MAX_BLUR_PX`] pixels.
    pub fn check(&self) -> Result<(), ConfigError> {
        check_side("width_px", self.width)?;
        check_side("height_px", self.height)?;
        check_range("pixel_noise", self.pixel_noise, &PIXEL_NOISE, "grey levels")?;
        check_range("blur_px", self.blur, &(0.0..=MAX_BLUR_PX), "px")
    }
}

/// Coverage of pixel (x, y) by a disk (centre c, radius r, pixels), 4 × 4 supersampled on its rim.
fn disk_coverage(x: u32, y: u32, c: [f64; 2], r: f64) -> f64 {
    let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
    let d = ((px - c[0]).powi(2) + (py - c[1]).powi(2)).sqrt();
    if d <= r - 0.75 {
        return 1.0;
    }
    if d >= r + 0.75 {
        return 0.0;
    }
    let mut inside = 0;
    for i in 0..4 {
        for j in 0..4 {
            let (sx, sy) = (
                x as f64 + (i as f64 + 0.5) / 4.0,
                y as f64 + (j as f64 + 0.5) / 4.0,
            );
            if (sx - c[0]).powi(2) + (sy - c[1]).powi(2) <= r * r {
                inside += 1;
            }
        }
    }
    inside as f64 / 16.0
}

/// Draws `scene` into `frame` (resized to the configured size if needed): black background,
/// links in `link_level`, white anti-aliased obstacle disks in front, then noise and blur.
/// A configuration outside [`RenderConfig::check`] is refused before anything is drawn.
pub fn render_scene(
    scene: &SceneView,
    config: &RenderConfig,
    noise: &mut Gaussian,
    frame: &mut GrayImage,
) -> Result<(), ConfigError> {
    config.check()?;
    if frame.dimensions() != (config.width, config.height) {
        *frame = GrayImage::new(config.width, config.height);
    }
    let (w, h) = (config.width as i64, config.height as i64);
    frame.fill(0);
    // Scale of the view (pixels per metre), for radii and widths.
    let p0 = config.view.to_pixel([0.0, 0.0]);
    let p1 = config.view.to_pixel([1.0, 0.0]);
    let scale = ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt();
    let clip =
        |lo: f64, hi: f64, n: i64| ((lo.floor() as i64).max(0), (hi.ceil() as i64).min(n - 1));
    for (a, b) in scene.links {
        let (pa, pb) = (
            config.view.to_pixel([a.x, a.y]),
            config.view.to_pixel([b.x, b.y]),
        );
        let half = scene.link_radius * scale;
        let (x0, x1) = clip(pa[0].min(pb[0]) - half, pa[0].max(pb[0]) + half, w);
        let (y0, y1) = clip(pa[1].min(pb[1]) - half, pa[1].max(pb[1]) + half, h);
        let (dx, dy) = (pb[0] - pa[0], pb[1] - pa[1]);
        let len2 = dx * dx + dy * dy;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let t = if len2 > 0.0 {
                    (((px - pa[0]) * dx + (py - pa[1]) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let (ex, ey) = (px - pa[0] - t * dx, py - pa[1] - t * dy);
                if ex * ex + ey * ey <= half * half {
                    frame.put_pixel(x as u32, y as u32, image::Luma([config.link_level]));
                }
            }
        }
    }
    for (centre, radius) in scene.obstacles {
        let c = config.view.to_pixel([centre.x, centre.y]);
        let r = radius * scale;
        let (x0, x1) = clip(c[0] - r - 1.0, c[0] + r + 1.0, w);
        let (y0, y1) = clip(c[1] - r - 1.0, c[1] + r + 1.0, h);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let cover = disk_coverage(x as u32, y as u32, c, r);
                if cover > 0.0 {
                    let under = frame.get_pixel(x as u32, y as u32)[0] as f64;
                    let g = cover * 255.0 + (1.0 - cover) * under;
                    frame.put_pixel(x as u32, y as u32, image::Luma([g.round() as u8]));
                }
            }
        }
    }
    // imageproc asserts σ > 0 in f32: a σ that rounds to 0 there is no blur.
    let sigma = config.blur as f32;
    if sigma > 0.0 {
        *frame = imageproc::filter::gaussian_blur_f32(frame, sigma);
    }
    if config.pixel_noise > 0.0 {
        for p in frame.pixels_mut() {
            let g = p[0] as f64 + config.pixel_noise * noise.sample();
            p[0] = g.round().clamp(0.0, 255.0) as u8;
        }
    }
    Ok(())
}
