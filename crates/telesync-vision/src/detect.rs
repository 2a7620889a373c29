//! Obstacle detection in one grayscale frame.

use std::path::Path;

use image::GrayImage;

use crate::VisionError;

/// How pixels are split into obstacle (white) and background.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Threshold {
    /// Pixels brighter than this level (0–255) are obstacle.
    Fixed(u8),
    /// Otsu's level, computed per frame.
    Otsu,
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

/// Reads an image file as 8-bit grayscale; an unreadable or empty image is an error.
pub fn load_gray(path: &Path) -> Result<GrayImage, VisionError> {
    let image = image::open(path).map_err(|e| VisionError::Image {
        file: path.into(),
        message: e.to_string(),
    })?;
    let gray = image.to_luma8();
    if gray.width() == 0 || gray.height() == 0 {
        return Err(VisionError::EmptyImage {
            file: path.into(),
            width: gray.width(),
            height: gray.height(),
        });
    }
    Ok(gray)
}

/// A horizontal run of pixels above the threshold: row, first and last column.
#[derive(Debug, Clone, Copy)]
struct Run {
    y: u32,
    x0: u32,
    x1: u32,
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
/// The components are labelled run by run (union–find over horizontal runs) rather than with
/// imageproc's per-pixel labelling: a frame is mostly background, and runs make one frame about
/// ten times cheaper, which keeps the camera pipeline inside the experiment's time budget.
pub fn detect(frame: &GrayImage, config: &DetectorConfig) -> Vec<Detection> {
    let level = match config.threshold {
        Threshold::Fixed(level) => level,
        Threshold::Otsu => imageproc::contrast::otsu_level(frame),
    };
    let (w, h) = frame.dimensions();
    let raw = frame.as_raw();
    // Weights are grey levels above half the threshold, so that dark robot pixels around a blob
    // (below that floor) do not pull its centroid.
    let floor = level as f64 / 2.0;
    let mut runs: Vec<Run> = Vec::new();
    let mut parent: Vec<usize> = Vec::new();
    let mut previous_row = 0..0;
    for y in 0..h {
        let row = &raw[(y * w) as usize..((y + 1) * w) as usize];
        let row_start = runs.len();
        let mut x = 0;
        while x < w as usize {
            if row[x] > level {
                let x0 = x;
                while x < w as usize && row[x] > level {
                    x += 1;
                }
                let run = Run {
                    y,
                    x0: x0 as u32,
                    x1: (x - 1) as u32,
                };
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
        area: u32,
        x0: u32,
        y0: u32,
        x1: u32,
        y1: u32,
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
                x0: u32::MAX,
                y0: u32::MAX,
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
            let g = raw[(r.y * w + x) as usize] as f64 - floor;
            b.sw += g;
            b.su += g * (x as f64 + 0.5);
            b.sv += g * (r.y as f64 + 0.5);
        }
    }
    let mut detections = Vec::new();
    for b in blobs.iter_mut().filter(|b| b.area >= config.min_area) {
        let (x0, y0) = (b.x0.saturating_sub(2), b.y0.saturating_sub(2));
        let (x1, y1) = ((b.x1 + 2).min(w - 1), (b.y1 + 2).min(h - 1));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let g = raw[(y * w + x) as usize];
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
                area: b.area,
            });
        }
    }
    detections
}
