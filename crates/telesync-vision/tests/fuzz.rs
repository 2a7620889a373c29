//! Seeded fuzzing of what reads outside input: the detector on random frames, the renderer on
//! random scenes, the calibration on random point sets and the calibration loader on mutated
//! files. Each must answer (a result or an error) and never panic; what it answers must hold
//! together. The case counts are printed; the whole file runs in a few seconds.

use std::path::Path;

use nalgebra::Vector3;
use telesync_core::rng::SplitMix64;
use telesync_core::sensing::{Gaussian, SceneView};
use telesync_vision::*;

fn below(rng: &mut SplitMix64, n: u64) -> u64 {
    rng.next_u64() % n
}

/// A random frame: noise, blobs on a dark ground, stripes, or one flat level.
fn random_frame(rng: &mut SplitMix64) -> image::GrayImage {
    let (w, h) = (below(rng, 97) as u32, below(rng, 97) as u32);
    let mut frame = image::GrayImage::new(w, h);
    match below(rng, 4) {
        0 => frame.pixels_mut().for_each(|p| p[0] = rng.next_u64() as u8),
        1 => {
            for _ in 0..below(rng, 8) {
                let (cx, cy) = (
                    rng.uniform(-5.0, w as f64 + 5.0),
                    rng.uniform(-5.0, h as f64 + 5.0),
                );
                let (r, level) = (rng.uniform(0.0, 20.0), rng.next_u64() as u8);
                for (x, y, p) in frame.enumerate_pixels_mut() {
                    if (x as f64 + 0.5 - cx).powi(2) + (y as f64 + 0.5 - cy).powi(2) <= r * r {
                        p[0] = level;
                    }
                }
            }
        }
        2 => {
            let period = 1 + below(rng, 5) as u32;
            for (x, y, p) in frame.enumerate_pixels_mut() {
                p[0] = if (x / period + y).is_multiple_of(2) {
                    255
                } else {
                    0
                };
            }
        }
        _ => {
            let level = rng.next_u64() as u8;
            frame.pixels_mut().for_each(|p| p[0] = level);
        }
    }
    frame
}

#[test]
fn the_detector_answers_every_random_frame_consistently() {
    let mut rng = SplitMix64::new(11);
    let cases = 4_000;
    let mut blobs = 0;
    for case in 0..cases {
        let frame = random_frame(&mut rng);
        let config = DetectorConfig {
            threshold: if below(&mut rng, 2) == 0 {
                Threshold::Otsu
            } else {
                Threshold::Fixed(rng.next_u64() as u8)
            },
            min_area: below(&mut rng, 30) as u32,
        };
        let found = detect(&frame, &config).unwrap();
        let (w, h) = (frame.width() as f64, frame.height() as f64);
        let mut area = 0;
        for d in &found {
            assert!(
                (0.0..=w).contains(&d.pixel[0]) && (0.0..=h).contains(&d.pixel[1]),
                "case {case}: centroid {:?} outside {w} × {h}",
                d.pixel
            );
            assert!(d.area >= config.min_area.max(1), "case {case}");
            area += d.area;
        }
        assert!(area <= frame.width() * frame.height(), "case {case}");
        blobs += found.len();
    }
    eprintln!("detector: {cases} random frames up to 96 × 96, {blobs} blobs found, no panic");
}

/// Finite, huge, NaN or infinite.
fn wild(rng: &mut SplitMix64, scale: f64) -> f64 {
    match below(rng, 10) {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => -f64::INFINITY,
        3 => rng.uniform(-1e300, 1e300),
        _ => rng.uniform(-scale, scale),
    }
}

#[test]
fn the_renderer_draws_any_scene_without_panicking() {
    let mut rng = SplitMix64::new(12);
    let cases = 2_000;
    let mut noise = Gaussian::new(3);
    let mut frame = image::GrayImage::new(1, 1);
    for case in 0..cases {
        let config = RenderConfig {
            width: 1 + below(&mut rng, 64) as u32,
            height: 1 + below(&mut rng, 64) as u32,
            view: Calibration::for_view(64, 64, [0.0, 0.0], rng.uniform(1.0, 1e3)).unwrap(),
            link_level: rng.next_u64() as u8,
            pixel_noise: rng.uniform(0.0, 255.0),
            blur: if below(&mut rng, 4) == 0 {
                rng.uniform(0.0, 3.0)
            } else {
                0.0
            },
        };
        let obstacles: Vec<(Vector3<f64>, f64)> = (0..below(&mut rng, 4))
            .map(|_| {
                let p = Vector3::new(wild(&mut rng, 0.1), wild(&mut rng, 0.1), 0.0);
                (p, wild(&mut rng, 0.05))
            })
            .collect();
        let links: Vec<(Vector3<f64>, Vector3<f64>)> = (0..below(&mut rng, 4))
            .map(|_| {
                let a = Vector3::new(wild(&mut rng, 0.1), wild(&mut rng, 0.1), 0.0);
                let b = Vector3::new(wild(&mut rng, 0.1), wild(&mut rng, 0.1), 0.0);
                (a, b)
            })
            .collect();
        let scene = SceneView {
            time: 0.0,
            obstacles: &obstacles,
            links: &links,
            link_radius: wild(&mut rng, 0.02),
        };
        render_scene(&scene, &config, &mut noise, &mut frame).unwrap();
        assert_eq!(
            frame.dimensions(),
            (config.width, config.height),
            "case {case}"
        );
        detect(&frame, &DetectorConfig::default()).unwrap();
    }
    eprintln!("renderer: {cases} random scenes (NaN, infinite and huge positions), no panic");
}

/// 4 to 8 pairs, some repeated, some on a line, some far away or not finite.
fn random_pairs(rng: &mut SplitMix64) -> Vec<PointPair> {
    let n = 3 + below(rng, 6) as usize;
    let mut pairs: Vec<PointPair> = (0..n)
        .map(|_| PointPair {
            pixel: [rng.uniform(0.0, 640.0), rng.uniform(0.0, 480.0)],
            workspace: [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.0)],
        })
        .collect();
    match below(rng, 5) {
        0 => pairs[1] = pairs[0],
        1 => {
            let t = rng.uniform(-2.0, 2.0);
            let (a, b) = (pairs[0].pixel, pairs[1].pixel);
            pairs[2].pixel = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        }
        2 => {
            let k = below(rng, n as u64) as usize;
            pairs[k].workspace[below(rng, 2) as usize] = wild(rng, 0.5);
        }
        _ => {}
    }
    pairs
}

#[test]
fn the_calibration_fits_or_refuses_every_random_point_set() {
    let mut rng = SplitMix64::new(13);
    let cases = 3_000;
    let mut fitted = 0;
    for case in 0..cases {
        let pairs = random_pairs(&mut rng);
        let Ok(calibration) = Calibration::from_points(&pairs) else {
            continue;
        };
        fitted += 1;
        assert!(
            calibration.pixel_to_workspace.iter().all(|x| x.is_finite())
                && calibration.workspace_to_pixel.iter().all(|x| x.is_finite()),
            "case {case}"
        );
        // Four pairs in general position are met exactly.
        if pairs.len() == 4 {
            for p in &pairs {
                let w = calibration.to_workspace(p.pixel);
                let e = (w[0] - p.workspace[0]).hypot(w[1] - p.workspace[1]);
                assert!(e < 1e-6, "case {case}: {e} m off at {p:?}");
            }
        }
    }
    eprintln!(
        "calibration: {cases} random point sets, {fitted} fitted, the rest refused, no panic"
    );
}

/// One random edit of a file: a byte changed, removed, or a token inserted; or a truncation.
fn mutate(rng: &mut SplitMix64, text: &str) -> String {
    const TOKENS: [&str; 16] = [
        "[",
        "]",
        "=",
        ",",
        ".",
        "-",
        "0",
        "9",
        "e",
        "\n",
        "\"",
        "inf",
        "nan",
        "[[points]]",
        "homography",
        "1e400",
    ];
    let mut bytes = text.as_bytes().to_vec();
    for _ in 0..1 + below(rng, 4) {
        if bytes.is_empty() {
            break;
        }
        let at = below(rng, bytes.len() as u64) as usize;
        match below(rng, 4) {
            0 => bytes[at] = rng.next_u64() as u8,
            1 => {
                bytes.remove(at);
            }
            2 => {
                let token = TOKENS[below(rng, TOKENS.len() as u64) as usize];
                bytes.splice(at..at, token.bytes());
            }
            _ => bytes.truncate(at),
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

#[test]
fn the_calibration_loader_answers_every_mutated_file() {
    let view = Calibration::for_view(640, 480, [0.0, -0.225], 640.0).unwrap();
    let seeds = [
        view.to_toml(),
        Calibration::from_points(&view.points)
            .unwrap()
            .to_toml()
            .lines()
            .filter(|l| !l.starts_with("homography"))
            .collect::<Vec<_>>()
            .join("\n"),
    ];
    let mut rng = SplitMix64::new(14);
    let cases = 6_000;
    let (mut read, mut refused_with_line) = (0, 0);
    for case in 0..cases {
        let text = mutate(&mut rng, &seeds[case % 2]);
        match Calibration::parse(&text, Path::new("calib.toml")) {
            Ok(c) => {
                read += 1;
                assert!(
                    c.pixel_to_workspace.iter().all(|x| x.is_finite()),
                    "case {case}"
                );
                assert!(
                    c.workspace_to_pixel.iter().all(|x| x.is_finite()),
                    "case {case}"
                );
            }
            Err(VisionError::Calibration {
                file,
                line,
                message,
            }) => {
                assert_eq!(file, Path::new("calib.toml"));
                assert!(!message.is_empty());
                if let Some(line) = line {
                    assert!(
                        line >= 1 && line <= text.lines().count().max(1) + 1,
                        "case {case}: line {line}\n{text}"
                    );
                    refused_with_line += 1;
                }
            }
            Err(e) => panic!("case {case}: {e}"),
        }
    }
    eprintln!(
        "calibration loader: {cases} mutated files, {read} read, {refused_with_line} refused with a line, no panic"
    );
    assert_eq!(
        read + refused_with_line,
        cases,
        "every refusal names its line"
    );
}
