//! Obstacle detection in one grayscale frame.

use std::path::Path;

use image::{GrayImage, ImageReader};
use serde::Deserialize;

use crate::limits::MAX_IMAGE_SIDE_PX;
use crate::VisionError;

/// How pixels are split into obstacle (white) and background.
///
/// In TOML: a grey level (`threshold = 128`) or `threshold = "otsu"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(from = "ThresholdSetting")]
pub enum Threshold {
    /// Pixels brighter than this level (0–255) are obstacle.
    Fixed(u8),
    /// Otsu's level, computed per frame.
    Otsu,
}

/// The two spellings of a threshold in a file; `expecting` replaces serde's "did not match any
/// variant" with what the user may write.
#[derive(Deserialize)]
#[serde(
    untagged,
    expecting = "a grey level 0-255, or \"otsu\" for Otsu's threshold"
)]
enum ThresholdSetting {
    Level(u8),
    Named(ThresholdName),
}

#[derive(Deserialize)]
#[serde(rename_all = "lowercase")]
enum ThresholdName {
    Otsu,
}

impl From<ThresholdSetting> for Threshold {
    fn from(setting: ThresholdSetting) -> Self {
        match setting {
            ThresholdSetting::Level(level) => Threshold::Fixed(level),
            ThresholdSetting::Named(ThresholdName::Otsu) => Threshold::Otsu,
        }
    }
}

/// Detector settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorConfig {
    pub threshold: Threshold,
    /// Smallest blob kept (pixels).
    pub min_area: u32,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            threshold: Threshold::Otsu,
            min_area: 20,
        }
    }
}

/// One blob.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Sub-pixel centroid (u, v) in pixels, pixel centres at half-integers.
    pub pixel: [f64; 2],
    /// Pixels above the threshold.
    pub area: u32,
}

/// The frames at `path`: the file itself, or a folder's PNG/JPEG files (by extension, any case)
/// in name order. A folder without any is an error.
pub fn frame_files(path: &Path) -> Result<Vec<std::path::PathBuf>, VisionError> {
    if !path.is_dir() {
        return Ok(vec![path.to_path_buf()]);
    }
    let entries = std::fs::read_dir(path).map_err(|e| VisionError::Io {
        path: path.into(),
        message: e.to_string(),
    })?;
    let mut files: Vec<std::path::PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(VisionError::NoFrames { path: path.into() });
    }
    Ok(files)
}

/// Reads an image file as 8-bit grayscale, its format (PNG or JPEG) taken from its content, not
/// its name. An unreadable, empty or larger than [`MAX_IMAGE_SIDE_PX`]-a-side image is an error;
/// the size is checked from the header, before anything is decoded.
pub fn load_gray(path: &Path) -> Result<GrayImage, VisionError> {
    let error = |message: String| VisionError::Image {
        file: path.into(),
        message,
    };
    let reader = || {
        ImageReader::open(path)
            .and_then(|r| r.with_guessed_format())
            .map_err(|e| error(e.to_string()))
    };
    let (width, height) = reader()?
        .into_dimensions()
        .map_err(|e| error(e.to_string()))?;
    check_frame_size(path, width, height)?;
    let image = reader()?.decode().map_err(|e| error(e.to_string()))?;
    let gray = image.to_luma8();
    check_frame_size(path, gray.width(), gray.height())?;
    Ok(gray)
}

/// A frame must have 1 to [`MAX_IMAGE_SIDE_PX`] pixels on each side.
fn check_frame_size(path: &Path, width: u32, height: u32) -> Result<(), VisionError> {
    if width == 0 || height == 0 {
        return Err(VisionError::EmptyImage {
            file: path.into(),
            width,
            height,
        });
    }
    if width > MAX_IMAGE_SIDE_PX || height > MAX_IMAGE_SIDE_PX {
        return Err(VisionError::ImageTooLarge {
            file: path.into(),
            width,
            height,
            max: MAX_IMAGE_SIDE_PX,
        });
    }
    Ok(())
}

/// A horizontal run of pixels above the threshold: row, first and last column.
#[derive(Debug, Clone, Copy)]
struct Run {
    y: usize,
    x0: usize,
    x1: usize,
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Finds the white blobs of a frame, in order of their first pixel (top to bottom).
///
/// Threshold → connected components (8-connected) → blobs of at least `min_area` pixels → the
/// grey-level-weighted centroid of each blob: its own pixels plus the pixels below the threshold
/// in its bounding box grown by two pixels, each weighted by its grey level above half the
/// threshold. The weights follow the anti-aliased rim, which puts the centroid well inside a
/// pixel, and ignore a dark robot behind the obstacle.
///
/// The components are labelled run by run (union–find over horizontal runs).
///
/// A frame wider or taller than [`MAX_IMAGE_SIDE_PX`] is refused; an empty one has no blob.
pub fn detect(frame: &GrayImage, config: &DetectorConfig) -> Result<Vec<Detection>, VisionError> {
    let (w, h) = frame.dimensions();
    if w > MAX_IMAGE_SIDE_PX || h > MAX_IMAGE_SIDE_PX {
        return Err(VisionError::FrameTooLarge {
            width: w,
            height: h,
            max: MAX_IMAGE_SIDE_PX,
        });
    }
    if w == 0 || h == 0 {
        return Ok(Vec::new());
    }
    let level = match config.threshold {
        Threshold::Fixed(level) => level,
        Threshold::Otsu => imageproc::contrast::otsu_level(frame),
    };
    let (w, h) = (w as usize, h as usize);
    let raw = frame.as_raw();
    // Weights are grey levels above half the threshold, so that dark robot pixels around a blob
    // (below that floor) do not pull its centroid.
    let floor = level as f64 / 2.0;
    let mut runs: Vec<Run> = Vec::new();
    let mut parent: Vec<usize> = Vec::new();
    let mut previous_row = 0..0;
    for y in 0..h {
        let row = &raw[y * w..(y + 1) * w];
        let row_start = runs.len();
        let mut x = 0;
        while x < w {
            if row[x] > level {
                let x0 = x;
                while x < w && row[x] > level {
                    x += 1;
                }
                let run = Run { y, x0, x1: x - 1 };
                let id = runs.len();
                runs.push(run);
                parent.push(id);
                for p in previous_row.clone() {
                    let q: Run = runs[p];
                    if q.x0 <= run.x1 + 1 && run.x0 <= q.x1 + 1 {
                        let (a, b) = (find(&mut parent, p), find(&mut parent, id));
                        if a != b {
                            parent[a.max(b)] = a.min(b);
                        }
                    }
                }
            } else {
                x += 1;
            }
        }
        previous_row = row_start..runs.len();
    }
    // Blobs: area and bounding box per root, in order of first run.
    #[derive(Clone, Copy)]
    struct Blob {
        area: usize,
        x0: usize,
        y0: usize,
        x1: usize,
        y1: usize,
        sw: f64,
        su: f64,
        sv: f64,
    }
    let mut blob_of_root = vec![usize::MAX; runs.len()];
    let mut blobs: Vec<Blob> = Vec::new();
    for i in 0..runs.len() {
        let root = find(&mut parent, i);
        if blob_of_root[root] == usize::MAX {
            blob_of_root[root] = blobs.len();
            blobs.push(Blob {
                area: 0,
                x0: usize::MAX,
                y0: usize::MAX,
                x1: 0,
                y1: 0,
                sw: 0.0,
                su: 0.0,
                sv: 0.0,
            });
        }
        let b = &mut blobs[blob_of_root[root]];
        let r = runs[i];
        b.area += r.x1 - r.x0 + 1;
        b.x0 = b.x0.min(r.x0);
        b.x1 = b.x1.max(r.x1);
        b.y0 = b.y0.min(r.y);
        b.y1 = b.y1.max(r.y);
        for x in r.x0..=r.x1 {
            let g = raw[r.y * w + x] as f64 - floor;
            b.sw += g;
            b.su += g * (x as f64 + 0.5);
            b.sv += g * (r.y as f64 + 0.5);
        }
    }
    let mut detections = Vec::new();
    for b in blobs
        .iter_mut()
        .filter(|b| b.area >= config.min_area as usize)
    {
        let (x0, y0) = (b.x0.saturating_sub(2), b.y0.saturating_sub(2));
        let (x1, y1) = ((b.x1 + 2).min(w - 1), (b.y1 + 2).min(h - 1));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let g = raw[y * w + x];
                if g <= level && g as f64 > floor {
                    let g = g as f64 - floor;
                    b.sw += g;
                    b.su += g * (x as f64 + 0.5);
                    b.sv += g * (y as f64 + 0.5);
                }
            }
        }
        if b.sw > 0.0 {
            detections.push(Detection {
                pixel: [b.su / b.sw, b.sv / b.sw],
                // At most MAX_IMAGE_SIDE_PX² pixels, which fits a u32.
                area: b.area as u32,
            });
        }
    }
    Ok(detections)
}
