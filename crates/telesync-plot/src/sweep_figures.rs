//! A sweep's figures: per method, the cumulative distribution over the scenarios of the run's
//! minimum clearance, and of its maximum tracking error.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::style::{Result, FONT};

/// One method's values over the scenarios (m).
#[derive(Debug, Clone)]
pub struct MethodSample {
    pub method: String,
    pub values: Vec<f64>,
}

/// Colour-blind-safe colours, one per method in order.
const COLOURS: [RGBColor; 6] = [
    RGBColor(0, 90, 181),
    RGBColor(230, 159, 0),
    RGBColor(220, 50, 32),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
];

fn draw_cdf<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    samples: &[MethodSample],
    scale: f64,
    zero_line: bool,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let finite = || {
        samples
            .iter()
            .flat_map(|s| s.values.iter().copied())
            .filter(|v| v.is_finite())
            .map(|v| v * scale)
    };
    let lo = finite().fold(f64::INFINITY, f64::min).min(0.0);
    let hi = finite().fold(f64::NEG_INFINITY, f64::max).max(lo + 1e-3);
    let pad = 0.05 * (hi - lo);
    let mut chart = ChartBuilder::on(root)
        .caption(title, (FONT, 26))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(60)
        .build_cartesian_2d(lo - pad..hi + pad, 0.0..1.0)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("fraction of scenarios ≤ x")
        .label_style((FONT, 16))
        .draw()?;
    if zero_line {
        chart.draw_series(LineSeries::new(
            [(0.0, 0.0), (0.0, 1.0)],
            BLACK.stroke_width(1),
        ))?;
    }
    for (k, s) in samples.iter().enumerate() {
        let mut v: Vec<f64> = s.values.iter().copied().filter(|v| v.is_finite()).collect();
        v.sort_by(|a, b| a.total_cmp(b));
        let len = v.len().max(1) as f64;
        let colour = COLOURS[k % COLOURS.len()];
        let steps = v.iter().enumerate().flat_map(|(i, &x)| {
            [
                (x * scale, i as f64 / len),
                (x * scale, (i + 1) as f64 / len),
            ]
        });
        chart
            .draw_series(LineSeries::new(steps, colour.stroke_width(2)))?
            .label(s.method.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 16))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()?;
    Ok(())
}

figure!(
    clearance_cdf,
    "The CDF of each run's minimum clearance (values in m, drawn in mm); left of 0 is collision.",
    |root, samples: &[MethodSample]| {
        draw_cdf(
            root,
            "Minimum clearance over the sweep, per method",
            "minimum clearance of the run (mm; < 0: collision)",
            samples,
            1e3,
            true,
        )
    }
);

figure!(
    tracking_error_cdf,
    "The CDF of each run's maximum tracking error after the transient (m, drawn in mm).",
    |root, samples: &[MethodSample]| {
        draw_cdf(
            root,
            "Maximum tracking error over the sweep, per method",
            "maximum tracking error after the transient (mm)",
            samples,
            1e3,
            false,
        )
    }
);
