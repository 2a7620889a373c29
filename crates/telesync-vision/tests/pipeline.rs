//! The camera pipeline finds disks where they are, through a calibration that round-trips.

use std::path::Path;

use nalgebra::Vector3;
use telesync_core::sensing::{Gaussian, SceneView};
use telesync_vision::*;

fn view() -> Calibration {
    Calibration::for_view(640, 480, [0.0, -0.225], 640.0).unwrap()
}

fn frame_with(disks: &[([f64; 2], f64)], noise: f64, seed: u64) -> image::GrayImage {
    let obstacles: Vec<(Vector3<f64>, f64)> = disks
        .iter()
        .map(|(p, r)| (Vector3::new(p[0], p[1], 0.0), *r))
        .collect();
    let links = [(Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.1, -0.2, 0.0))];
    let scene = SceneView {
        time: 0.0,
        obstacles: &obstacles,
        links: &links,
        link_radius: 0.01,
    };
    let config = RenderConfig {
        width: 640,
        height: 480,
        view: view(),
        link_level: 40,
        pixel_noise: noise,
        blur: 0.0,
    };
    let mut frame = image::GrayImage::new(1, 1);
    render_scene(&scene, &config, &mut Gaussian::new(seed), &mut frame).unwrap();
    frame
}

fn centroid_errors(noise: f64, threshold: Threshold) -> f64 {
    let calibration = view();
    let mut worst: f64 = 0.0;
    for k in 0..40 {
        // Sub-pixel positions spread over the image, 20 mm disks (12.8 px radius).
        let p = [-0.3 + 0.0137 * k as f64, -0.35 + 0.00731 * k as f64];
        let frame = frame_with(&[(p, 0.02)], noise, k);
        let found = detect(
            &frame,
            &DetectorConfig {
                threshold,
                min_area: 20,
            },
        )
        .unwrap();
        assert_eq!(found.len(), 1, "one disk, one detection (k = {k})");
        let expected = calibration.to_pixel(p);
        let e = ((found[0].pixel[0] - expected[0]).powi(2)
            + (found[0].pixel[1] - expected[1]).powi(2))
        .sqrt();
        worst = worst.max(e);
    }
    worst
}

#[test]
fn a_disk_is_found_at_its_sub_pixel_centre() {
    let clean = centroid_errors(0.0, Threshold::Fixed(128));
    assert!(clean < 0.2, "centroid error {clean} px without noise");
    let otsu = centroid_errors(0.0, Threshold::Otsu);
    assert!(otsu < 0.2, "centroid error {otsu} px with Otsu's threshold");
    let noisy = centroid_errors(10.0, Threshold::Fixed(128));
    eprintln!("largest centroid error: {clean:.3} px clean, {otsu:.3} px with Otsu, {noisy:.3} px with σ = 10");
    assert!(
        noisy < 0.5,
        "centroid error {noisy} px with σ = 10 grey levels"
    );
}

#[test]
fn the_calibration_round_trips_between_pixels_and_workspace() {
    // Estimated from four pairs of a tilted, perspective view.
    let truth = nalgebra::Matrix3::new(
        1.6e-3, 2.0e-4, -0.5, -1.0e-4, -1.5e-3, 0.1, 1.0e-5, 2.0e-5, 1.0,
    );
    let truth = Calibration::from_homography(truth, vec![]).unwrap();
    let pairs: Vec<PointPair> = [
        [10.0, 20.0],
        [600.0, 30.0],
        [620.0, 450.0],
        [40.0, 470.0],
        [320.0, 240.0],
    ]
    .into_iter()
    .map(|pixel| PointPair {
        pixel,
        workspace: truth.to_workspace(pixel),
    })
    .collect();
    let estimated = Calibration::from_points(&pairs).unwrap();
    for u in (0..640).step_by(64) {
        for v in (0..480).step_by(48) {
            let p = [u as f64 + 0.3, v as f64 + 0.7];
            let w = estimated.to_workspace(p);
            let t = truth.to_workspace(p);
            assert!(
                ((w[0] - t[0]).powi(2) + (w[1] - t[1]).powi(2)).sqrt() < 1e-6,
                "workspace error at {p:?}"
            );
            let back = estimated.to_pixel(w);
            assert!(((back[0] - p[0]).powi(2) + (back[1] - p[1]).powi(2)).sqrt() < 1e-6);
        }
    }
    // And it survives its TOML file.
    let reread = Calibration::parse(&estimated.to_toml(), Path::new("calib.toml")).unwrap();
    assert!(
        (reread.pixel_to_workspace - estimated.pixel_to_workspace)
            .abs()
            .max()
            < 1e-12
    );
}

#[test]
fn detected_obstacles_land_within_half_a_millimetre_of_the_truth() {
    let calibration = Calibration::from_points(&view().points).unwrap();
    for (k, p) in [[-0.12, -0.28], [0.0314, -0.2711], [0.2, -0.4]]
        .into_iter()
        .enumerate()
    {
        let frame = frame_with(&[(p, 0.02)], 0.0, k as u64);
        let found = detect(&frame, &DetectorConfig::default()).unwrap();
        let w = calibration.to_workspace(found[0].pixel);
        let error = ((w[0] - p[0]).powi(2) + (w[1] - p[1]).powi(2)).sqrt();
        eprintln!(
            "detected obstacle at {p:?}: {:.3} mm from the truth",
            error * 1e3
        );
        assert!(error < 0.0005, "{error} m at {p:?}");
    }
}

#[test]
fn no_obstacle_gives_no_detection_and_two_give_two() {
    let none = frame_with(&[], 0.0, 1);
    assert!(detect(
        &none,
        &DetectorConfig {
            threshold: Threshold::Fixed(128),
            min_area: 20
        }
    )
    .unwrap()
    .is_empty());
    let two = frame_with(&[([-0.2, -0.3], 0.02), ([0.15, -0.1], 0.025)], 10.0, 2);
    let found = detect(
        &two,
        &DetectorConfig {
            threshold: Threshold::Fixed(128),
            min_area: 20,
        },
    )
    .unwrap();
    assert_eq!(found.len(), 2);
    // The robot's dark links are never an obstacle, even with Otsu's threshold on a busy frame.
    let found = detect(&two, &DetectorConfig::default()).unwrap();
    assert_eq!(found.len(), 2);
}

#[test]
fn unreadable_or_empty_images_are_clear_errors() {
    let dir = std::env::temp_dir().join(format!("telesync-vision-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let garbage = dir.join("garbage.png");
    std::fs::write(&garbage, b"not a png").unwrap();
    let message = load_gray(&garbage).unwrap_err().to_string();
    assert!(
        message.contains("garbage.png") && message.contains("cannot read the image"),
        "{message}"
    );
    let missing = load_gray(&dir.join("missing.png")).unwrap_err().to_string();
    assert!(missing.contains("missing.png"), "{missing}");
    let empty = dir.join("empty.png");
    std::fs::write(&empty, b"").unwrap();
    assert!(load_gray(&empty).is_err());
    std::fs::remove_dir_all(&dir).ok();
}
