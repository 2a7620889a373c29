//! The paper's figures from telesync runs, drawn with plotters into PNG and SVG.
//!
//! - Figure 4: master target and slave tool paths.
//! - Figure 5: x and y synchronization errors against time.
//! - Figure 6: the slave arm and the obstacle at the closest approach (optimal term on solid,
//!   off dashed).
//! - Figure 7: joint angles with the ±q* limits.
//!
//! Text is set in DejaVu Sans, embedded, so figures need no system fonts.

use std::error::Error;
use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// One run's time series, as the figures need them.
#[derive(Debug, Clone, Default)]
pub struct RunSeries {
    pub label: String,
    /// Time (s).
    pub t: Vec<f64>,
    /// Slave target (m, task x-y).
    pub target: Vec<[f64; 2]>,
    /// Slave tool (m).
    pub tool: Vec<[f64; 2]>,
    /// Error target − tool (m).
    pub error: Vec<[f64; 2]>,
    /// Joint angles (rad), one vector per joint.
    pub q: Vec<Vec<f64>>,
    /// The arm and obstacle at this run's closest approach.
    pub closest: Option<Configuration>,
    /// Snapshots at a fixed interval, for the animation.
    pub frames: Vec<Configuration>,
}

/// A snapshot of the arm and the obstacles.
#[derive(Debug, Clone, Default)]
pub struct Configuration {
    pub t: f64,
    /// Base, every joint and the tool (m, x-y), in chain order.
    pub chain: Vec<[f64; 2]>,
    /// Obstacle centres and radii (m).
    pub obstacles: Vec<([f64; 2], f64)>,
    /// The smallest link clearance at that time (m) and the link (1-based).
    pub clearance: f64,
    pub link: usize,
}

pub mod sweep_figures;

type Result<T> = std::result::Result<T, Box<dyn Error>>;

const FONT: &str = "sans-serif";
const SIZE: (u32, u32) = (1000, 700);
const OPTIMAL: RGBColor = RGBColor(0, 90, 181);
const PID_ONLY: RGBColor = RGBColor(220, 50, 32);
const TARGET: RGBColor = RGBColor(60, 60, 60);

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular())
            .unwrap_or_else(|_| panic!("the embedded DejaVu font loads"));
    });
}

fn bounds(points: impl Iterator<Item = [f64; 2]>, margin: f64) -> ([f64; 2], [f64; 2]) {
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
fn equal_aspect(lo: [f64; 2], hi: [f64; 2], aspect: f64) -> ([f64; 2], [f64; 2]) {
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

macro_rules! figure {
    ($name:ident, $doc:literal, |$root:ident, $($arg:ident : $ty:ty),*| $body:block) => {
        #[doc = $doc]
        pub fn $name(stem: &Path, $($arg: $ty),*) -> Result<Vec<PathBuf>> {
            fn draw<DB: DrawingBackend>($root: &DrawingArea<DB, Shift>, $($arg: $ty),*) -> Result<()>
            where
                DB::ErrorType: 'static,
            $body
            register_font();
            let png = stem.with_extension("png");
            let svg = stem.with_extension("svg");
            {
                let root = BitMapBackend::new(&png, SIZE).into_drawing_area();
                root.fill(&WHITE)?;
                draw(&root, $($arg),*)?;
                root.present()?;
            }
            {
                let root = SVGBackend::new(&svg, SIZE).into_drawing_area();
                root.fill(&WHITE)?;
                draw(&root, $($arg),*)?;
                root.present()?;
            }
            Ok(vec![png, svg])
        }
    };
}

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

/// The run as an animated SVG (SMIL): the arm of each run and the obstacle, one snapshot per
/// frame of `frames`, played in real time, over the master's scaled path. Written by hand because
/// plotters draws still images; the animation is a few `<animate>` elements.
pub fn animation_svg(
    path: &Path,
    optimal: &RunSeries,
    pid: Option<&RunSeries>,
) -> std::io::Result<PathBuf> {
    use std::fmt::Write as _;
    let duration = optimal.frames.last().map_or(1.0, |f| f.t).max(1e-3);
    let all = optimal
        .frames
        .iter()
        .chain(pid.iter().flat_map(|p| p.frames.iter()))
        .flat_map(|f| {
            f.chain
                .iter()
                .copied()
                .chain(f.obstacles.iter().map(|(c, _)| *c))
        })
        .chain(optimal.target.iter().copied());
    let (lo, hi) = bounds(all, 0.12);
    let (lo, hi) = equal_aspect(lo, hi, 1.4);
    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
    let stroke = w / 200.0;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="980" height="700" viewBox="{} {} {w} {h}">"#,
        lo[0], -hi[1]
    );
    let _ = writeln!(
        svg,
        r#"<rect x="{}" y="{}" width="{w}" height="{h}" fill="white"/>"#,
        lo[0], -hi[1]
    );
    let _ = writeln!(svg, r#"<g transform="scale(1,-1)">"#);
    let points = |chain: &[[f64; 2]]| {
        chain
            .iter()
            .map(|p| format!("{:.4},{:.4}", p[0], p[1]))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let target: Vec<[f64; 2]> = optimal.target.iter().step_by(4).copied().collect();
    let _ = writeln!(
        svg,
        r##"<polyline points="{}" fill="none" stroke="#bbbbbb" stroke-width="{stroke}"/>"##,
        points(&target)
    );
    let mut arm = |series: &RunSeries, color: &str, dash: &str| {
        let Some(first) = series.frames.first() else {
            return;
        };
        let values: Vec<String> = series.frames.iter().map(|f| points(&f.chain)).collect();
        let _ = writeln!(
            svg,
            r#"<polyline points="{}" fill="none" stroke="{color}" stroke-width="{}" stroke-dasharray="{dash}" stroke-linejoin="round"><animate attributeName="points" dur="{duration}s" repeatCount="indefinite" calcMode="discrete" values="{}"/></polyline>"#,
            points(&first.chain),
            2.5 * stroke,
            values.join(";")
        );
    };
    if let Some(pid) = pid {
        arm(
            pid,
            "#dc3220",
            &format!("{} {}", 4.0 * stroke, 2.5 * stroke),
        );
    }
    arm(optimal, "#005ab5", "none");
    if let Some(first) = optimal.frames.first() {
        for (k, (centre, radius)) in first.obstacles.iter().enumerate() {
            let xs: Vec<String> = optimal
                .frames
                .iter()
                .map(|f| format!("{:.4}", f.obstacles[k].0[0]))
                .collect();
            let ys: Vec<String> = optimal
                .frames
                .iter()
                .map(|f| format!("{:.4}", f.obstacles[k].0[1]))
                .collect();
            let _ = writeln!(
                svg,
                r##"<circle cx="{}" cy="{}" r="{radius}" fill="#888888" fill-opacity="0.5" stroke="#333333" stroke-width="{stroke}"><animate attributeName="cx" dur="{duration}s" repeatCount="indefinite" calcMode="discrete" values="{}"/><animate attributeName="cy" dur="{duration}s" repeatCount="indefinite" calcMode="discrete" values="{}"/></circle>"##,
                centre[0],
                centre[1],
                xs.join(";"),
                ys.join(";")
            );
        }
    }
    let _ = writeln!(svg, "</g>");
    let size = h / 28.0;
    let _ = writeln!(
        svg,
        r##"<text x="{}" y="{}" font-family="DejaVu Sans, sans-serif" font-size="{size}" fill="#005ab5">{} (solid)</text>"##,
        lo[0] + w * 0.02,
        -hi[1] + h * 0.06,
        optimal.label
    );
    if let Some(pid) = pid {
        let _ = writeln!(
            svg,
            r##"<text x="{}" y="{}" font-family="DejaVu Sans, sans-serif" font-size="{size}" fill="#dc3220">{} (dashed)</text>"##,
            lo[0] + w * 0.02,
            -hi[1] + h * 0.11,
            pid.label
        );
    }
    let _ = writeln!(svg, "</svg>");
    let out = path.with_extension("svg");
    std::fs::write(&out, svg)?;
    Ok(out)
}
