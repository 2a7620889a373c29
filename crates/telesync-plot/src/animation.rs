//! The run as an animated SVG (SMIL), written by hand: plotters draws still images.

use std::path::{Path, PathBuf};

use crate::style::{bounds, equal_aspect};
use crate::RunSeries;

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
