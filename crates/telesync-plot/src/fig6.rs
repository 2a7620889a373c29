//! Figure 6: the arm and the obstacle at each run's closest approach.

use plotters::prelude::*;

use crate::style::{bounds, equal_aspect, Result, FONT, OPTIMAL, PID_ONLY};
use crate::{Configuration, RunSeries};

fn draw_arm<DB: DrawingBackend>(
    chart: &mut ChartContext<
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    c: &Configuration,
    color: RGBColor,
    dashed: bool,
    label: String,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let points: Vec<(f64, f64)> = c.chain.iter().map(|p| (p[0], p[1])).collect();
    let style = color.stroke_width(5);
    if dashed {
        chart
            .draw_series(DashedLineSeries::new(points.clone(), 10, 6, style))?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(3)));
    } else {
        chart
            .draw_series(LineSeries::new(points.clone(), style))?
            .label(label)
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color.stroke_width(3)));
    }
    chart.draw_series(points.iter().map(|&p| Circle::new(p, 5, color.filled())))?;
    for (centre, radius) in &c.obstacles {
        let steps = 64;
        let circle: Vec<(f64, f64)> = (0..=steps)
            .map(|i| {
                let a = i as f64 / steps as f64 * std::f64::consts::TAU;
                (centre[0] + radius * a.cos(), centre[1] + radius * a.sin())
            })
            .collect();
        chart.draw_series(std::iter::once(Polygon::new(
            circle.clone(),
            color.mix(0.25).filled(),
        )))?;
        chart.draw_series(std::iter::once(PathElement::new(
            circle,
            color.stroke_width(2),
        )))?;
    }
    Ok(())
}

figure!(fig6_configurations, "Figure 6: the arm and the obstacle at the closest approach, optimal term on (solid) and off (dashed).", |root, optimal: &RunSeries, pid: Option<&RunSeries>| {
    let configs: Vec<&Configuration> = optimal.closest.iter().chain(pid.and_then(|p| p.closest.as_ref())).collect();
    let pts = configs.iter().flat_map(|c| c.chain.iter().copied().chain(c.obstacles.iter().flat_map(|(p, r)| [[p[0] - r, p[1] - r], [p[0] + r, p[1] + r]])));
    let (lo, hi) = bounds(pts.chain(std::iter::once([0.0, 0.0])), 0.1);
    let (lo, hi) = equal_aspect(lo, hi, 1.55);
    let mut chart = ChartBuilder::on(root)
        .caption("Fig. 6 — slave configurations at the closest approach", (FONT, 26))
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(lo[0]..hi[0], lo[1]..hi[1])?;
    chart.configure_mesh().x_desc("x (m)").y_desc("y (m)").label_style((FONT, 16)).draw()?;
    if let Some(c) = &optimal.closest {
        let label = format!("{}: t = {:.1} s, clearance {:+.1} mm (link {})", optimal.label, c.t, 1e3 * c.clearance, c.link);
        draw_arm(&mut chart, c, OPTIMAL, false, label)?;
    }
    if let Some(c) = pid.and_then(|p| p.closest.as_ref()) {
        let label = format!("{}: t = {:.1} s, clearance {:+.1} mm (link {})", pid.unwrap().label, c.t, 1e3 * c.clearance, c.link);
        draw_arm(&mut chart, c, PID_ONLY, true, label)?;
    }
    chart.configure_series_labels().label_font((FONT, 16)).background_style(WHITE.mix(0.9)).border_style(BLACK).draw()?;
    Ok(())
});
