//! Figure 4: the master's target path and the slave's tool paths, equal axes.

use plotters::prelude::*;

use crate::style::{bounds, equal_aspect, FONT, OPTIMAL, PID_ONLY, TARGET};
use crate::RunSeries;

figure!(
    fig4_trajectories,
    "Figure 4: the master's target path and the slave's tool paths.",
    |root, optimal: &RunSeries, pid: Option<&RunSeries>| {
        let all = optimal
            .target
            .iter()
            .chain(&optimal.tool)
            .chain(pid.iter().flat_map(|p| p.tool.iter()))
            .copied();
        let (lo, hi) = bounds(all, 0.08);
        let (lo, hi) = equal_aspect(lo, hi, 1.55);
        let mut chart = ChartBuilder::on(root)
            .caption("Fig. 4 — master/slave Cartesian trajectories", (FONT, 26))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(lo[0]..hi[0], lo[1]..hi[1])?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style((FONT, 16))
            .draw()?;
        chart
            .draw_series(LineSeries::new(
                optimal.target.iter().map(|p| (p[0], p[1])),
                TARGET.stroke_width(3),
            ))?
            .label("master target (scaled)")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], TARGET.stroke_width(3)));
        chart
            .draw_series(LineSeries::new(
                optimal.tool.iter().map(|p| (p[0], p[1])),
                OPTIMAL.stroke_width(2),
            ))?
            .label(format!("slave, {}", optimal.label))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], OPTIMAL.stroke_width(2)));
        if let Some(pid) = pid {
            chart
                .draw_series(DashedLineSeries::new(
                    pid.tool.iter().map(|p| (p[0], p[1])),
                    6,
                    4,
                    PID_ONLY.stroke_width(2),
                ))?
                .label(format!("slave, {}", pid.label))
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], PID_ONLY.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .label_font((FONT, 16))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    }
);
