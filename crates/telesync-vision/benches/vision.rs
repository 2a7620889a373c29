//! One 640 × 480 frame: rendering it, and threshold-to-positions. `cargo bench -p telesync-vision`.

use nalgebra::Vector3;
use telesync_core::sensing::{Gaussian, ObstacleCamera, SceneView};
use telesync_vision::{
    detect, render_scene, Calibration, DetectorConfig, RenderConfig, Threshold, VisionCamera,
};

fn main() {
    divan::main();
}

fn config() -> RenderConfig {
    RenderConfig {
        width: 640,
        height: 480,
        view: Calibration::for_view(640, 480, [0.0, -0.225], 640.0).unwrap(),
        link_level: 40,
        pixel_noise: 0.0,
        blur: 0.0,
    }
}

/// Obstacle disks (centre, radius) and link segments (start, end).
type Scene = (Vec<(Vector3<f64>, f64)>, Vec<(Vector3<f64>, Vector3<f64>)>);

fn scene_parts() -> Scene {
    let obstacles = vec![(Vector3::new(-0.05, -0.28, 0.0), 0.02)];
    let links = vec![
        (Vector3::zeros(), Vector3::new(0.1, -0.17, 0.0)),
        (Vector3::new(0.1, -0.17, 0.0), Vector3::new(0.2, -0.28, 0.0)),
        (Vector3::new(0.2, -0.28, 0.0), Vector3::new(0.24, -0.3, 0.0)),
    ];
    (obstacles, links)
}

#[divan::bench]
fn render_frame(bencher: divan::Bencher) {
    let (obstacles, links) = scene_parts();
    let scene = SceneView {
        time: 0.0,
        obstacles: &obstacles,
        links: &links,
        link_radius: 0.01,
    };
    let config = config();
    let mut noise = Gaussian::new(1);
    let mut frame = image::GrayImage::new(640, 480);
    bencher.bench_local(|| render_scene(&scene, &config, &mut noise, &mut frame).unwrap());
}

#[divan::bench]
fn detect_frame(bencher: divan::Bencher) {
    let (obstacles, links) = scene_parts();
    let scene = SceneView {
        time: 0.0,
        obstacles: &obstacles,
        links: &links,
        link_radius: 0.01,
    };
    let config = config();
    let mut frame = image::GrayImage::new(640, 480);
    render_scene(&scene, &config, &mut Gaussian::new(1), &mut frame).unwrap();
    let detector = DetectorConfig {
        threshold: Threshold::Fixed(128),
        min_area: 20,
    };
    bencher.bench_local(|| detect(&frame, &detector).unwrap().len());
}

#[divan::bench]
fn camera_frame_render_and_detect(bencher: divan::Bencher) {
    let (obstacles, links) = scene_parts();
    let scene = SceneView {
        time: 0.0,
        obstacles: &obstacles,
        links: &links,
        link_radius: 0.01,
    };
    let mut camera = VisionCamera::new(
        config(),
        DetectorConfig {
            threshold: Threshold::Fixed(128),
            min_area: 20,
        },
        1,
    )
    .unwrap();
    let mut out = Vec::new();
    bencher.bench_local(|| camera.capture(&scene, &mut out).unwrap());
}
