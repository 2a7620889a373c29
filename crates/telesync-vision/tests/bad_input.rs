//! Bad camera settings, frames and calibration files are refused with an error that names the
//! setting or the file and line, never with a panic, an abort or a hang.

use std::path::Path;

use nalgebra::Vector3;
use telesync_core::sensing::{Gaussian, SceneView};
use telesync_vision::*;

/// The paper's camera section, as a scenario writes it.
const CAMERA: &str = r#"
mode = "vision"
rate_hz = 10.0
latency_s = 0.0
noise_m = 0.0
width_px = 640
height_px = 480
view_center_m = [0.0, -0.225]
pixels_per_m = 640.0
pixel_noise = 0.0
blur_px = 0.0
threshold = 128
min_area_px = 20
seed = 2
"#;

/// The camera section with `key = value` in place of the paper's line.
fn camera_with(key: &str, value: &str) -> String {
    CAMERA
        .lines()
        .map(|line| {
            if line.split('=').next().map(str::trim) == Some(key) {
                format!("{key} = {value}")
            } else {
                line.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn config_error(key: &str, value: &str) -> ConfigError {
    let config: CameraConfig = toml::from_str(&camera_with(key, value)).unwrap();
    match config.build() {
        Ok(_) => panic!("{key} = {value} was accepted"),
        Err(e) => e,
    }
}

#[test]
fn the_paper_camera_section_reads_as_the_default_camera() {
    let config: CameraConfig = toml::from_str(CAMERA).unwrap();
    assert_eq!(config, CameraConfig::default());
    assert_eq!(config.build().unwrap().name(), "vision");
    let otsu: CameraConfig = toml::from_str(&camera_with("threshold", "\"otsu\"")).unwrap();
    assert_eq!(otsu.threshold, Threshold::Otsu);
    let truth: CameraConfig = toml::from_str(&camera_with("mode", "\"true_position\"")).unwrap();
    assert_eq!(truth.build().unwrap().name(), "true_position");
}

#[test]
fn out_of_range_camera_settings_name_the_key_and_the_range() {
    for (key, value, range) in [
        ("pixels_per_m", "inf", "[1, 1000000] px/m"),
        ("pixels_per_m", "nan", "[1, 1000000] px/m"),
        ("pixels_per_m", "1e300", "[1, 1000000] px/m"),
        ("pixels_per_m", "1e-300", "[1, 1000000] px/m"),
        ("view_center_m", "[nan, 0.0]", "[-1000, 1000] m"),
        ("blur_px", "inf", "[0, 20] px"),
        ("blur_px", "1e5", "[0, 20] px"),
        ("blur_px", "-1.0", "[0, 20] px"),
        ("width_px", "100000", "1 to 4096 pixels"),
        ("height_px", "100000", "1 to 4096 pixels"),
        ("width_px", "0", "1 to 4096 pixels"),
        ("height_px", "0", "1 to 4096 pixels"),
        ("latency_s", "inf", "[0, 10] s"),
        ("pixel_noise", "inf", "[0, 255] grey levels"),
        ("noise_m", "inf", "[0, 1] m"),
        ("rate_hz", "0.0", "[0.01, 1000] Hz"),
    ] {
        let e = config_error(key, value);
        assert_eq!(e.key, key, "{key} = {value}: {e}");
        let message = e.to_string();
        assert!(message.contains(range), "{key} = {value}: {message}");
    }
}

#[test]
fn camera_sections_with_wrong_shapes_or_names_fail_to_parse_with_a_line() {
    for (key, value, says) in [
        ("view_center_m", "[0.0, -0.225, 1.0]", "exactly 2 numbers"),
        ("view_center_m", "[0.0]", "exactly 2 numbers"),
        ("threshold", "-1", "a grey level 0-255, or \"otsu\""),
        ("threshold", "256", "a grey level 0-255, or \"otsu\""),
        ("threshold", "\"otsuu\"", "a grey level 0-255, or \"otsu\""),
        ("mode", "\"visoin\"", "expected `true_position` or `vision`"),
        ("width_px", "-5", "u32"),
    ] {
        let text = camera_with(key, value);
        let e = toml::from_str::<CameraConfig>(&text).unwrap_err();
        let message = e.message().to_string();
        assert!(message.contains(says), "{key} = {value}: {message}");
        let line = text[..e.span().unwrap().start].matches('\n').count() + 1;
        let expected = text.lines().position(|l| l.starts_with(key)).unwrap() + 1;
        assert_eq!(line, expected, "{key} = {value}: {message}");
    }
    let unknown = format!("{CAMERA}blur = 1.0\n");
    let e = toml::from_str::<CameraConfig>(&unknown).unwrap_err();
    assert!(e.message().contains("unknown field `blur`"), "{e}");
}

#[test]
fn a_degenerate_view_is_an_error_not_a_panic() {
    for ppm in [f64::NAN, f64::INFINITY, 1e300, 1e-300, 0.0, -640.0] {
        let e = Calibration::for_view(640, 480, [0.0, -0.225], ppm).unwrap_err();
        assert_eq!(e.key, "pixels_per_m", "{ppm}");
    }
    let e = Calibration::for_view(640, 480, [f64::NAN, 0.0], 640.0).unwrap_err();
    assert_eq!(e.key, "view_center_m");
    let e = Calibration::for_view(0, 480, [0.0, 0.0], 640.0).unwrap_err();
    assert_eq!(e.key, "width_px");
    let e = Calibration::for_view(640, 100_000, [0.0, 0.0], 640.0).unwrap_err();
    assert_eq!(e.key, "height_px");
    // The bounds themselves are fine views.
    for ppm in [1.0, 1e6] {
        let view = Calibration::for_view(4096, 1, [1e3, -1e3], ppm).unwrap();
        let centre = view.to_workspace([2048.0, 0.5]);
        assert!((centre[0] - 1e3).abs() < 1e-9 && (centre[1] + 1e3).abs() < 1e-9);
    }
}

fn scene_render(config: &RenderConfig) -> Result<image::GrayImage, ConfigError> {
    let obstacles = [(Vector3::new(0.0, -0.2, 0.0), 0.02)];
    let scene = SceneView {
        time: 0.0,
        obstacles: &obstacles,
        links: &[],
        link_radius: 0.01,
    };
    let mut frame = image::GrayImage::new(1, 1);
    render_scene(&scene, config, &mut Gaussian::new(1), &mut frame).map(|()| frame)
}

#[test]
fn rendering_refuses_unbounded_blur_and_sizes_before_allocating() {
    let good = CameraConfig::default().render().unwrap();
    for (blur, ok) in [
        (f64::INFINITY, false),
        (1e5, false),
        (20.0, true),
        (1e-300, true),
    ] {
        let config = RenderConfig {
            blur,
            ..good.clone()
        };
        let result = scene_render(&config);
        assert_eq!(result.is_ok(), ok, "blur {blur}: {result:?}");
        if let Err(e) = result {
            assert_eq!(e.key, "blur_px");
        }
    }
    let huge = RenderConfig {
        width: 100_000,
        height: 100_000,
        ..good.clone()
    };
    assert_eq!(scene_render(&huge).unwrap_err().key, "width_px");
    assert!(VisionCamera::new(huge, DetectorConfig::default(), 1).is_err());
    let empty = RenderConfig { width: 0, ..good };
    assert_eq!(scene_render(&empty).unwrap_err().key, "width_px");
}

#[test]
fn detection_refuses_frames_beyond_the_bound_and_finds_nothing_in_an_empty_one() {
    let wide = image::GrayImage::from_pixel(MAX_IMAGE_SIDE_PX + 1, 1, image::Luma([255]));
    let e = detect(&wide, &DetectorConfig::default()).unwrap_err();
    assert!(e.to_string().contains("at most 4096 × 4096"), "{e}");
    let widest = image::GrayImage::from_pixel(MAX_IMAGE_SIDE_PX, 2, image::Luma([255]));
    let found = detect(&widest, &DetectorConfig::default()).unwrap();
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].area, 2 * MAX_IMAGE_SIDE_PX);
    let empty = image::GrayImage::new(0, 0);
    assert!(detect(&empty, &DetectorConfig::default())
        .unwrap()
        .is_empty());
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("telesync-vision-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn frames_are_read_by_content_and_bounded_in_size() {
    let dir = temp_dir("frames");
    let mut frame = image::GrayImage::new(40, 30);
    frame.put_pixel(10, 10, image::Luma([200]));
    // A PNG named .jpg is still a PNG.
    let misnamed = dir.join("frame.jpg");
    frame
        .write_to(
            &mut std::fs::File::create(&misnamed).unwrap(),
            image::ImageFormat::Png,
        )
        .unwrap();
    let read = load_gray(&misnamed).unwrap();
    assert_eq!(read.dimensions(), (40, 30));
    assert_eq!(read.get_pixel(10, 10)[0], 200);
    // A 5000-pixel-wide frame is refused from its header.
    let wide = dir.join("wide.png");
    image::GrayImage::new(5000, 1).save(&wide).unwrap();
    let message = load_gray(&wide).unwrap_err().to_string();
    assert!(
        message.contains("wide.png") && message.contains("5000 × 1") && message.contains("4096"),
        "{message}"
    );
    // A header claiming 100 000 × 100 000 pixels (a 10 GB frame) is refused before decoding.
    let bomb = dir.join("bomb.png");
    std::fs::write(&bomb, png_header(100_000, 100_000)).unwrap();
    let message = load_gray(&bomb).unwrap_err().to_string();
    assert!(
        message.contains("100000 × 100000") && message.contains("at most 4096 × 4096"),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A PNG signature, IHDR chunk (8-bit grey), an empty IDAT and IEND: a header, no pixels.
fn png_header(width: u32, height: u32) -> Vec<u8> {
    // CRC-32 (IEEE, reflected), bit by bit: enough for one 17-byte chunk.
    let crc = |bytes: &[u8]| {
        let mut c = !0u32;
        for &b in bytes {
            c ^= b as u32;
            for _ in 0..8 {
                c = if c & 1 == 1 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
            }
        }
        !c
    };
    let mut header = b"IHDR".to_vec();
    header.extend(width.to_be_bytes());
    header.extend(height.to_be_bytes());
    header.extend([8, 0, 0, 0, 0]);
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    for chunk in [header, b"IDAT".to_vec(), b"IEND".to_vec()] {
        png.extend((chunk.len() as u32 - 4).to_be_bytes());
        png.extend(&chunk);
        png.extend(crc(&chunk).to_be_bytes());
    }
    png
}

/// The line and message of a calibration file's error.
fn calibration_error(text: &str) -> (Option<usize>, String) {
    match Calibration::parse(text, Path::new("calib.toml")) {
        Ok(c) => panic!("accepted:\n{text}\n{c:?}"),
        Err(VisionError::Calibration { line, message, .. }) => (line, message),
        Err(e) => panic!("{e}"),
    }
}

fn points_file(points: &[[f64; 4]]) -> String {
    let mut text = String::from("# calibration\n");
    for p in points {
        text += &format!(
            "\n[[points]]\npixel = [{:?}, {:?}]\nworkspace = [{:?}, {:?}]\n",
            p[0], p[1], p[2], p[3]
        );
    }
    text
}

#[test]
fn calibration_files_name_the_line_of_what_is_wrong() {
    let square = [
        [0.0, 0.0, 0.0, 0.0],
        [640.0, 0.0, 1.0, 0.0],
        [640.0, 480.0, 1.0, 1.0],
        [0.0, 480.0, 0.0, 1.0],
    ];
    assert!(Calibration::parse(&points_file(&square), Path::new("calib.toml")).is_ok());
    // Each `[[points]]` table starts 4 lines after the previous one, the first on line 3.
    let table_line = |i: usize| 3 + 4 * i;
    let (line, message) = calibration_error(&points_file(&square[..3]));
    assert!(
        message.contains("at least 4 point pairs, got 3"),
        "{message}"
    );
    assert!(
        line.is_some_and(|l| (table_line(2)..table_line(3)).contains(&l)),
        "{line:?}"
    );

    let mut duplicate = square;
    duplicate[3] = duplicate[1];
    let (line, message) = calibration_error(&points_file(&duplicate));
    assert!(message.contains("point pairs 2 and 4"), "{message}");
    assert!(
        line.is_some_and(|l| (table_line(3)..table_line(4)).contains(&l)),
        "{line:?}"
    );

    let mut collinear = square;
    collinear[2] = [320.0, 0.0, 0.5, 0.0];
    let (line, message) = calibration_error(&points_file(&collinear));
    assert!(
        message.contains("point pairs 1, 2 and 3 are collinear in the image"),
        "{message}"
    );
    assert!(
        line.is_some_and(|l| (table_line(2)..table_line(3)).contains(&l)),
        "{line:?}"
    );

    let (line, message) = calibration_error("");
    assert_eq!(line, Some(1));
    assert!(
        message.contains("no `homography` and no `[[points]]`"),
        "{message}"
    );

    let singular = "# comment\nhomography = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]]\n";
    let (line, message) = calibration_error(singular);
    assert_eq!(line, Some(2));
    assert!(message.contains("singular"), "{message}");

    let four_by_four = "\n\nhomography = [\n  [1.0, 0.0, 0.0, 0.0],\n  [0.0, 1.0, 0.0, 0.0],\n  [0.0, 0.0, 1.0, 0.0],\n  [0.0, 0.0, 0.0, 1.0],\n]\n";
    let (line, message) = calibration_error(four_by_four);
    assert_eq!(line, Some(3));
    assert!(
        message.contains("3 rows of 3 numbers") && message.contains("got 4 row(s)"),
        "{message}"
    );

    let three_numbers =
        points_file(&square).replace("pixel = [640.0, 0.0]", "pixel = [640.0, 0.0, 7.0]");
    let (line, message) = calibration_error(&three_numbers);
    assert!(message.contains("exactly 2 numbers"), "{message}");
    assert_eq!(line, Some(table_line(1) + 1));

    let huge = points_file(&square).replace("workspace = [1.0, 1.0]", "workspace = [1e300, 1.0]");
    let (line, message) = calibration_error(&huge);
    assert!(message.contains("point pair 3"), "{message}");
    assert!(
        line.is_some_and(|l| (table_line(2)..table_line(3)).contains(&l)),
        "{line:?}"
    );

    let (line, message) = calibration_error("homography = [[1.0, 0.0, 0.0]]\nextra = 1\n");
    assert_eq!(line, Some(2));
    assert!(message.contains("unknown field `extra`"), "{message}");
}

#[test]
fn an_oversized_calibration_file_is_refused_unread() {
    let dir = temp_dir("calibration");
    let path = dir.join("big.toml");
    std::fs::write(&path, "#".repeat(MAX_FILE_BYTES as usize + 1)).unwrap();
    let message = Calibration::load(&path).unwrap_err().to_string();
    assert!(
        message.contains("big.toml") && message.contains("at most 1048576"),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
