//! What the figures share: the embedded font, the colours, axes ranges from the data, and the
//! `figure!` macro that draws one figure into a PNG and an SVG.

use std::error::Error;
use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;

pub(crate) type Result<T> = std::result::Result<T, Box<dyn Error>>;

pub(crate) const FONT: &str = "sans-serif";
pub(crate) const SIZE: (u32, u32) = (1000, 700);
pub(crate) const OPTIMAL: RGBColor = RGBColor(0, 90, 181);
pub(crate) const PID_ONLY: RGBColor = RGBColor(220, 50, 32);
pub(crate) const TARGET: RGBColor = RGBColor(60, 60, 60);

pub(crate) fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .unwrap_or_else(|_| panic!("the embedded DejaVu font loads"));
    });
}

pub(crate) fn bounds(points: impl Iterator<Item = [f64; 2]>, margin: f64) -> ([f64; 2], [f64; 2]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for k in 0..2 {
            if p[k].is_finite() {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    for k in 0..2 {
        if !lo[k].is_finite() {
            (lo[k], hi[k]) = (-1.0, 1.0);
        }
        let pad = margin * (hi[k] - lo[k]).max(1e-6);
        lo[k] -= pad;
        hi[k] += pad;
    }
    (lo, hi)
}

/// Equal x and y scales: widens the smaller range to the plot's aspect ratio.
pub(crate) fn equal_aspect(lo: [f64; 2], hi: [f64; 2], aspect: f64) -> ([f64; 2], [f64; 2]) {
    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
    let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let (w, h) = if w / h > aspect {
        (w, w / aspect)
    } else {
        (h * aspect, h)
    };
    (
        [c[0] - w / 2.0, c[1] - h / 2.0],
        [c[0] + w / 2.0, c[1] + h / 2.0],
    )
}

/// Encodes a `SIZE` RGB buffer as PNG.
pub(crate) fn write_png(path: &Path, rgb: &[u8]) -> Result<()> {
    image::save_buffer_with_format(
        path,
        rgb,
        SIZE.0,
        SIZE.1,
        image::ExtendedColorType::Rgb8,
        image::ImageFormat::Png,
    )?;
    Ok(())
}

/// `figure!(name, doc, |root, args…| body)`: a public `name(stem, args…)` that draws `body` on
/// a PNG and an SVG backend and returns both paths.
macro_rules! figure {
    ($name:ident, $doc:literal, |$root:ident, $($arg:ident : $ty:ty),*| $body:block) => {
        #[doc = $doc]
        pub fn $name(stem: &std::path::Path, $($arg: $ty),*) -> $crate::style::Result<Vec<std::path::PathBuf>> {
            fn draw<DB: DrawingBackend>($root: &DrawingArea<DB, plotters::coord::Shift>, $($arg: $ty),*) -> $crate::style::Result<()>
            where
                DB::ErrorType: 'static,
            $body
            $crate::style::register_font();
            let png = stem.with_extension("png");
            let svg = stem.with_extension("svg");
            {
                let mut rgb = vec![0u8; 3 * $crate::style::SIZE.0 as usize * $crate::style::SIZE.1 as usize];
                {
                    let root = BitMapBackend::with_buffer(&mut rgb, $crate::style::SIZE).into_drawing_area();
                    root.fill(&WHITE)?;
                    draw(&root, $($arg),*)?;
                    root.present()?;
                }
                $crate::style::write_png(&png, &rgb)?;
            }
            {
                let root = SVGBackend::new(&svg, $crate::style::SIZE).into_drawing_area();
                root.fill(&WHITE)?;
                draw(&root, $($arg),*)?;
                root.present()?;
            }
            Ok(vec![png, svg])
        }
    };
}
