//! Figure 5: x and y synchronization errors against time, the initial transient off scale.

use plotters::prelude::*;

use crate::style::{FONT, OPTIMAL, PID_ONLY};
use crate::RunSeries;

figure!(
    fig5_errors,
    "Figure 5: x and y synchronization errors against time.",
    |root, optimal: &RunSeries, pid: Option<&RunSeries>, transient: f64| {
        let panels = root.split_evenly((2, 1));
        for (k, panel) in panels.iter().enumerate() {
            let axis = ["x", "y"][k];
            let after = |s: &RunSeries| {
                s.t.iter()
                    .zip(&s.error)
                    .filter(|(t, _)| **t >= transient)
                    .map(|(_, e)| e[k].abs())
                    .fold(0.0, f64::max)
            };
            let span = after(optimal).max(pid.map_or(0.0, after)).max(1e-4) * 1.3;
            let t_end = *optimal.t.last().unwrap_or(&1.0);
            let mut chart = ChartBuilder::on(panel)
                .caption(
                    format!("Fig. 5 — {axis} error (initial transient off scale)"),
                    (FONT, 22),
                )
                .margin(15)
                .x_label_area_size(45)
                .y_label_area_size(80)
                .build_cartesian_2d(0.0..t_end, -span..span)?;
            chart
                .configure_mesh()
                .x_desc("t (s)")
                .y_desc(format!("e_{axis} (m)"))
                .label_style((FONT, 15))
                .draw()?;
            let clip = |e: f64| e.clamp(-span, span);
            chart
                .draw_series(LineSeries::new(
                    optimal
                        .t
                        .iter()
                        .zip(&optimal.error)
                        .map(|(t, e)| (*t, clip(e[k]))),
                    OPTIMAL.stroke_width(2),
                ))?
                .label(optimal.label.clone())
                .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], OPTIMAL.stroke_width(2)));
            if let Some(pid) = pid {
                chart
                    .draw_series(DashedLineSeries::new(
                        pid.t.iter().zip(&pid.error).map(|(t, e)| (*t, clip(e[k]))),
                        6,
                        4,
                        PID_ONLY.stroke_width(2),
                    ))?
                    .label(pid.label.clone())
                    .legend(|(x, y)| {
                        PathElement::new([(x, y), (x + 20, y)], PID_ONLY.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .label_font((FONT, 15))
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .draw()?;
        }
        Ok(())
    }
);
