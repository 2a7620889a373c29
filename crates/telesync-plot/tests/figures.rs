//! Every figure draws its runs: a 1000 × 700 PNG with the runs' colours in it, an SVG, and an
//! animation with one `<animate>` per arm and per obstacle coordinate.

use std::path::PathBuf;

use telesync_plot::*;

/// A run whose tool circles the target with a small error; `shift` tells two runs apart.
fn run(label: &str, shift: f64) -> RunSeries {
    let n = 400;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.05).collect();
    let target: Vec<[f64; 2]> = t
        .iter()
        .map(|t| [0.1 * t.cos(), -0.3 + 0.1 * t.sin()])
        .collect();
    let error: Vec<[f64; 2]> = t
        .iter()
        .map(|t| [1e-3 * (3.0 * t).sin() + shift * 1e-3, 1e-3 * t.cos()])
        .collect();
    let tool = target
        .iter()
        .zip(&error)
        .map(|(p, e)| [p[0] - e[0], p[1] - e[1]])
        .collect();
    let q = (0..3)
        .map(|j| t.iter().map(|t| (t + j as f64).sin() + shift).collect())
        .collect();
    let snapshot = |t: f64| Configuration {
        t,
        chain: vec![
            [0.0, 0.0],
            [0.1, -0.17],
            [0.2 + shift * 0.01, -0.28],
            [0.24, -0.3],
        ],
        obstacles: vec![([-0.05 + 0.01 * t, -0.28], 0.02)],
        clearance: 0.01,
        link: 2,
    };
    RunSeries {
        label: label.into(),
        frames: (0..20).map(|k| snapshot(k as f64)).collect(),
        closest: Some(snapshot(5.0)),
        t,
        target,
        tool,
        error,
        q,
    }
}

/// Pixels of the PNG close to `color`.
fn pixels_of(png: &PathBuf, color: [u8; 3]) -> usize {
    let image = image::open(png).unwrap().to_rgb8();
    assert_eq!(image.dimensions(), (1000, 700), "{}", png.display());
    image
        .pixels()
        .filter(|p| (0..3).all(|k| (p[k] as i32 - color[k] as i32).abs() < 8))
        .count()
}

#[test]
fn every_figure_draws_both_runs_into_png_and_svg() {
    let dir = std::env::temp_dir().join(format!("telesync-plot-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (optimal, pid) = (run("optimal term on", 0.0), run("τ_O = 0", 1.0));
    let written = [
        fig4_trajectories(&dir.join("fig4"), &optimal, Some(&pid)).unwrap(),
        fig5_errors(&dir.join("fig5"), &optimal, Some(&pid), 3.0).unwrap(),
        fig6_configurations(&dir.join("fig6"), &optimal, Some(&pid)).unwrap(),
        fig7_joints(&dir.join("fig7"), &optimal, Some(&pid), 2.618).unwrap(),
    ];
    for (k, files) in written.iter().enumerate() {
        let [png, svg] = files.as_slice() else {
            panic!("figure {}: {files:?}", k + 4)
        };
        // The optimal run in blue; τ_O = 0 in red on figures 4 to 6 (figure 7 colours joints).
        let blue = pixels_of(png, [0, 90, 181]);
        let red = pixels_of(png, [220, 50, 32]);
        eprintln!("figure {}: {blue} blue and {red} red pixels", k + 4);
        assert!(blue > 200, "figure {}: {blue} blue pixels", k + 4);
        if k < 3 {
            assert!(red > 200, "figure {}: {red} red pixels", k + 4);
        }
        let svg = std::fs::read_to_string(svg).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains("optimal term on"),
            "figure {}",
            k + 4
        );
    }
    let animation = animation_svg(&dir.join("animation"), &optimal, Some(&pid)).unwrap();
    let text = std::fs::read_to_string(animation).unwrap();
    assert_eq!(
        text.matches("<animate ").count(),
        4,
        "two arms, obstacle x and y"
    );
    std::fs::remove_dir_all(&dir).ok();
}
