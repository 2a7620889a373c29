//! Figure 7: joint angles against time with the ±q* limits.

use plotters::prelude::*;

use crate::style::FONT;
use crate::RunSeries;

figure!(
    fig7_joints,
    "Figure 7: joint angles against time with the ±q* limits.",
    |root, optimal: &RunSeries, pid: Option<&RunSeries>, limit: f64| {
        let t_end = *optimal.t.last().unwrap_or(&1.0);
        let span = limit * 1.1;
        let mut chart = ChartBuilder::on(root)
            .caption("Fig. 7 — joint trajectories of the slave", (FONT, 26))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, -span..span)?;
        chart
            .configure_mesh()
            .x_desc("t (s)")
            .y_desc("q (rad)")
            .label_style((FONT, 16))
            .draw()?;
        let palette = [
            RGBColor(0, 90, 181),
            RGBColor(0, 150, 80),
            RGBColor(150, 60, 170),
            RGBColor(200, 120, 0),
            RGBColor(90, 90, 90),
            RGBColor(0, 160, 170),
            RGBColor(170, 30, 90),
        ];
        for (i, series) in optimal.q.iter().enumerate() {
            let color = palette[i % palette.len()];
            chart
                .draw_series(LineSeries::new(
                    optimal.t.iter().copied().zip(series.iter().copied()),
                    color.stroke_width(2),
                ))?
                .label(format!("q{} ({})", i + 1, optimal.label))
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], color.stroke_width(2))
                });
            if let Some(pid) = pid {
                chart.draw_series(DashedLineSeries::new(
                    pid.t.iter().copied().zip(pid.q[i].iter().copied()),
                    6,
                    4,
                    color.mix(0.6).stroke_width(1),
                ))?;
            }
        }
        for l in [limit, -limit] {
            chart.draw_series(DashedLineSeries::new(
                [(0.0, l), (t_end, l)],
                10,
                6,
                BLACK.stroke_width(2),
            ))?;
        }
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())?
            .label(format!(
                "±q* = {limit} rad (dashed black); dashed colours: {}",
                pid.map_or("—".to_string(), |p| p.label.clone())
            ))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperMiddle)
            .label_font((FONT, 15))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()?;
        Ok(())
    }
);
