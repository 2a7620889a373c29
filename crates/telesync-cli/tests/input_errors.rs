//! Bad input to the camera and model commands, and a scenario's bad camera: each is a clear
//! error on standard error and a failing exit status, never a panic, an abort or a hang.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn telesync(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_telesync"))
        .args(args)
        .output()
        .unwrap()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("telesync-input-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Fails cleanly (status 1 or clap's 2, not a panic's 101) with `says` on standard error.
fn assert_refused(output: &Output, says: &[&str], what: &str) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        matches!(output.status.code(), Some(1 | 2)),
        "{what}: status {:?}\n{stderr}",
        output.status
    );
    assert!(!stderr.contains("panicked"), "{what}: {stderr}");
    for s in says {
        assert!(stderr.contains(s), "{what}: expected {s:?} in\n{stderr}");
    }
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn calibrate_refuses_a_degenerate_view_naming_the_setting_and_its_range() {
    let dir = temp_dir("view");
    let out = dir.join("calib.toml");
    for (view, says) in [
        (
            "640,480,nan,-0.225,640",
            vec!["view_center_m", "[-1000, 1000]"],
        ),
        ("640,480,0,-0.225,inf", vec!["pixels_per_m", "[1, 1000000]"]),
        (
            "640,480,0,-0.225,1e300",
            vec!["pixels_per_m", "[1, 1000000]"],
        ),
        (
            "640,480,0,-0.225,1e-300",
            vec!["pixels_per_m", "[1, 1000000]"],
        ),
        ("inf,480,0,-0.225,640", vec!["width = inf", "1 to 4096"]),
        (
            "100000,480,0,-0.225,640",
            vec!["width = 100000", "1 to 4096"],
        ),
        ("640,0,0,-0.225,640", vec!["height = 0", "1 to 4096"]),
        (
            "640.5,480,0,-0.225,640",
            vec!["width = 640.5", "whole number"],
        ),
        ("640,480,0", vec!["5 numbers", "got 3"]),
        ("640,,0,-0.225,640", vec!["empty entry"]),
    ] {
        let output = telesync(&["calibrate", "--view", view, "--out", path(&out)]);
        assert_refused(&output, &says, view);
        assert!(!out.exists(), "{view}: no calibration written");
    }
    let output = telesync(&[
        "calibrate",
        "--view",
        "640,480,0,-0.225,640",
        "--out",
        path(&out),
    ]);
    assert!(output.status.success());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn calibrate_refuses_point_pairs_that_fix_no_homography() {
    let dir = temp_dir("points");
    let out = dir.join("calib.toml");
    let run = |points: &[&str]| {
        let mut args = vec!["calibrate"];
        for p in points {
            args.extend(["--point", p]);
        }
        args.extend(["--out", path(&out)]);
        telesync(&args)
    };
    let square = ["0,0,0,0", "640,0,1,0", "640,480,1,1", "0,480,0,1"];
    assert_refused(
        &run(&square[..3]),
        &["at least 4 point pairs, got 3"],
        "3 pairs",
    );
    assert_refused(
        &run(&["0,0,0,0", "640,0,1,0", "320,0,0.5,0", "0,480,0,1"]),
        &["point pairs 1, 2 and 3 are collinear"],
        "collinear",
    );
    assert_refused(
        &run(&["0,0,0,0", "640,0,1,0", "640,480,1,1", "640,0,1,0"]),
        &["point pairs 2 and 4 have the same image point"],
        "duplicate",
    );
    assert_refused(
        &run(&["0,0,0"]),
        &["expected 4 numbers u,v,x,y; got 3"],
        "short",
    );
    assert!(!out.exists());
    assert!(run(&square).status.success());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn detect_reports_and_skips_a_corrupt_frame_and_fails_at_the_end() {
    let dir = temp_dir("detect");
    let calibration = dir.join("calib.toml");
    assert!(telesync(&[
        "calibrate",
        "--view",
        "640,480,0,-0.225,640",
        "--out",
        path(&calibration)
    ])
    .status
    .success());
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let mut frame = image::GrayImage::new(64, 48);
    for (x, y, p) in frame.enumerate_pixels_mut() {
        if (x as i32 - 20).pow(2) + (y as i32 - 20).pow(2) < 64 {
            p[0] = 255;
        }
    }
    frame.save(frames.join("frame_000.png")).unwrap();
    std::fs::write(frames.join("frame_001.png"), b"not an image").unwrap();
    // A JPEG under a .png name is read as the JPEG it is.
    frame
        .write_to(
            &mut std::fs::File::create(frames.join("frame_002.png")).unwrap(),
            image::ImageFormat::Jpeg,
        )
        .unwrap();
    let output = telesync(&[
        "detect",
        path(&frames),
        "--calibration",
        path(&calibration),
        "--json",
    ]);
    assert_refused(
        &output,
        &["frame_001.png", "1 of 3 frames could not be read"],
        "a folder with a corrupt frame",
    );
    let stdout = String::from_utf8_lossy(&output.stdout);
    let lines: Vec<serde_json::Value> = stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2, "{stdout}");
    for (line, name) in lines.iter().zip(["frame_000.png", "frame_002.png"]) {
        assert!(line["file"].as_str().unwrap().ends_with(name), "{line}");
        let pixel = &line["detections"][0]["pixel"];
        let (u, v) = (pixel[0].as_f64().unwrap(), pixel[1].as_f64().unwrap());
        assert!((u - 20.0).abs() < 1.0 && (v - 20.0).abs() < 1.0, "{line}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

fn slave() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/slave_planar3.urdf")
        .to_str()
        .unwrap()
        .to_string()
}

#[test]
fn model_refuses_empty_entries_and_never_prints_null() {
    let urdf = slave();
    let output = telesync(&["model", &urdf, "--tool", "tool", "--q", ",,0,,0,,0,,"]);
    assert_refused(&output, &["--q", "empty entry"], "--q ,,0,,0,,0,,");
    let output = telesync(&["model", &urdf, "--tool", "tool", "--q", "0,0,0,"]);
    assert_refused(&output, &["empty entry"], "a trailing comma");
    // Velocities of 1e200 rad/s: the bias torques (∝ v²) overflow.
    let output = telesync(&[
        "model",
        &urdf,
        "--tool",
        "tool",
        "--q",
        "0,0,0",
        "--v",
        "1e200,1e200,1e200",
    ]);
    assert_refused(&output, &["bias[0] is not finite"], "--v 1e200");
    assert!(!String::from_utf8_lossy(&output.stdout).contains("null"));
    let output = telesync(&["model", &urdf, "--tool", "tool", "--q", "0,0.5,-0.2"]);
    assert!(output.status.success());
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["acceleration"].as_array().unwrap().len(), 3);
}

#[test]
fn a_scenario_camera_out_of_range_is_refused_before_the_run() {
    let dir = temp_dir("scenario-camera");
    let paper = telesync_sim::scenario::PAPER_SCENARIO;
    for (from, to, says) in [
        (
            "pixels_per_m = 640.0",
            "pixels_per_m = 1e300",
            ["pixels_per_m", "[1, 1000000]"],
        ),
        (
            "pixels_per_m = 640.0",
            "pixels_per_m = 1e-300",
            ["pixels_per_m", "[1, 1000000]"],
        ),
        ("blur_px = 0.0", "blur_px = inf", ["blur_px", "[0, 20]"]),
        ("blur_px = 0.0", "blur_px = 1e5", ["blur_px", "[0, 20]"]),
        (
            "width_px = 640",
            "width_px = 100000",
            ["width_px", "1 to 4096"],
        ),
        (
            "height_px = 480",
            "height_px = 0",
            ["height_px", "1 to 4096"],
        ),
        (
            "latency_s = 0.0",
            "latency_s = inf",
            ["latency_s", "[0, 10]"],
        ),
        (
            "pixel_noise = 0.0",
            "pixel_noise = inf",
            ["pixel_noise", "[0, 255]"],
        ),
        ("noise_m = 0.0", "noise_m = inf", ["noise_m", "[0, 1]"]),
    ] {
        assert!(paper.contains(from), "{from}");
        let scenario = dir.join("scenario.toml");
        std::fs::write(&scenario, paper.replace(from, to)).unwrap();
        let out = dir.join("out");
        let output = telesync(&[
            "run",
            path(&scenario),
            "--quiet",
            "--no-figures",
            "--out",
            path(&out),
        ]);
        assert_refused(&output, &says, to);
        assert!(!out.exists(), "{to}: nothing written");
    }
    std::fs::remove_dir_all(&dir).ok();
}
