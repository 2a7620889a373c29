//! Planar homography calibration between image pixels and the workspace plane.
//!
//! A camera looking at the plane z = 0 maps workspace points to pixels by a homography:
//! [x, y, w]ᵀ ∝ H [u, v, 1]ᵀ, eight degrees of freedom (H up to scale). Each pixel/workspace pair
//! gives two linear equations in the nine entries of H (the direct linear transform, DLT), so
//! four pairs with no three on a line fix it; more pairs are fitted in the least-squares sense,
//! after Hartley's normalization of both point sets (centroid at the origin, mean distance √2).
//!
//! Pairs that cannot fix H are refused by name: repeated points, three collinear points of four,
//! coordinates that are not finite or absurdly large.

use std::path::Path;

use nalgebra::{Matrix3, SMatrix, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;
use toml::Spanned;

use crate::limits::{check_range, check_side, PIXELS_PER_M, VIEW_CENTER_M};
use crate::{ConfigError, VisionError};

/// Most point pairs a calibration takes.
pub const MAX_POINT_PAIRS: usize = 256;
/// Largest coordinate of a point pair (pixels or metres).
pub const MAX_COORDINATE: f64 = 1e6;
/// Largest calibration file read (bytes).
pub const MAX_FILE_BYTES: u64 = 1 << 20;

/// One correspondence: a pixel (u right, v down, pixel centres at half-integers) and the
/// workspace point it sees (m, the slave's x-y plane).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointPair {
    #[serde(deserialize_with = "crate::exact::numbers")]
    pub pixel: [f64; 2],
    #[serde(deserialize_with = "crate::exact::numbers")]
    pub workspace: [f64; 2],
}

/// The homography H with [x, y, w]ᵀ ∝ H [u, v, 1]ᵀ, and the pairs it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub pixel_to_workspace: Matrix3<f64>,
    pub workspace_to_pixel: Matrix3<f64>,
    pub points: Vec<PointPair>,
}

/// Why point pairs or a matrix give no calibration. Pairs are numbered from 1 in messages and
/// from 0 in the fields.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum CalibrationError {
    #[error("a homography needs at least 4 point pairs, got {got}")]
    TooFewPoints { got: usize },
    #[error("at most {MAX_POINT_PAIRS} point pairs are read, got {got}")]
    TooManyPoints { got: usize },
    #[error("point pair {}: coordinates must be finite and within ±{MAX_COORDINATE:e}", .pair + 1)]
    OutOfRange { pair: usize },
    #[error("point pairs {} and {} have the same {space} point", .first + 1, .second + 1)]
    Duplicate {
        first: usize,
        second: usize,
        space: &'static str,
    },
    #[error(
        "point pairs {}, {} and {} are collinear in the {space}: a homography needs four points with no three on a line",
        .pairs[0] + 1, .pairs[1] + 1, .pairs[2] + 1
    )]
    Collinear {
        pairs: [usize; 3],
        space: &'static str,
    },
    #[error("the point pairs do not determine a homography (nearly collinear)")]
    Degenerate,
    #[error("the homography is singular (or its inverse is not finite)")]
    Singular,
}

/// The file as read; spans give the lines of errors found after parsing.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationFile {
    /// Pixel → workspace, row by row; estimated from `points` if absent.
    #[serde(default)]
    homography: Option<Spanned<Vec<Vec<f64>>>>,
    #[serde(default)]
    points: Vec<Spanned<PointPair>>,
}

/// The file as written.
#[derive(Serialize)]
struct CalibrationOut<'a> {
    homography: [[f64; 3]; 3],
    points: &'a [PointPair],
}

/// Hartley normalization: translate to the centroid, scale to mean distance √2.
fn normalizer(points: &[[f64; 2]]) -> Matrix3<f64> {
    let n = points.len() as f64;
    let cx = points.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = points.iter().map(|p| p[1]).sum::<f64>() / n;
    let mean = points
        .iter()
        .map(|p| ((p[0] - cx).powi(2) + (p[1] - cy).powi(2)).sqrt())
        .sum::<f64>()
        / n;
    let s = if mean > 0.0 {
        std::f64::consts::SQRT_2 / mean
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0)
}

fn apply(h: &Matrix3<f64>, p: [f64; 2]) -> [f64; 2] {
    let r = h * Vector3::new(p[0], p[1], 1.0);
    [r.x / r.z, r.y / r.z]
}

/// Whether c lies on the line through a and b: the sine of the angle at a below 1e-9.
fn collinear(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    let (ab, ac) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
    let cross = ab[0] * ac[1] - ab[1] * ac[0];
    cross.abs() <= 1e-9 * ab[0].hypot(ab[1]) * ac[0].hypot(ac[1])
}

/// The first three pairs collinear in the image or in the workspace.
fn collinear_triple(points: &[PointPair]) -> Option<CalibrationError> {
    let n = points.len();
    for (space, pick) in [
        (
            "image",
            (|p: &PointPair| p.pixel) as fn(&PointPair) -> [f64; 2],
        ),
        ("workspace", |p: &PointPair| p.workspace),
    ] {
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    if collinear(pick(&points[i]), pick(&points[j]), pick(&points[k])) {
                        return Some(CalibrationError::Collinear {
                            pairs: [i, j, k],
                            space,
                        });
                    }
                }
            }
        }
    }
    None
}

/// Counts, ranges and repeated points: what no homography can come from.
fn check_pairs(points: &[PointPair]) -> Result<(), CalibrationError> {
    if points.len() < 4 {
        return Err(CalibrationError::TooFewPoints { got: points.len() });
    }
    if points.len() > MAX_POINT_PAIRS {
        return Err(CalibrationError::TooManyPoints { got: points.len() });
    }
    if let Some(pair) = points.iter().position(|p| {
        p.pixel
            .iter()
            .chain(&p.workspace)
            .any(|x| !(x.abs() <= MAX_COORDINATE))
    }) {
        return Err(CalibrationError::OutOfRange { pair });
    }
    for second in 1..points.len() {
        for first in 0..second {
            let (a, b) = (&points[first], &points[second]);
            let space = if a.pixel == b.pixel {
                "image"
            } else if a.workspace == b.workspace {
                "workspace"
            } else {
                continue;
            };
            return Err(CalibrationError::Duplicate {
                first,
                second,
                space,
            });
        }
    }
    if points.len() == 4 {
        if let Some(e) = collinear_triple(points) {
            return Err(e);
        }
    }
    Ok(())
}

impl Calibration {
    /// Estimates the homography from 4 to [`MAX_POINT_PAIRS`] pairs (normalized DLT).
    pub fn from_points(points: &[PointPair]) -> Result<Self, CalibrationError> {
        check_pairs(points)?;
        let pixels: Vec<[f64; 2]> = points.iter().map(|p| p.pixel).collect();
        let world: Vec<[f64; 2]> = points.iter().map(|p| p.workspace).collect();
        let (tp, tw) = (normalizer(&pixels), normalizer(&world));
        // AᵀA accumulated from the two DLT rows of each pair; h is its least eigenvector.
        let mut ata = SMatrix::<f64, 9, 9>::zeros();
        for (p, w) in pixels.iter().zip(&world) {
            let [u, v] = apply(&tp, *p);
            let [x, y] = apply(&tw, *w);
            let rows = [
                [-u, -v, -1.0, 0.0, 0.0, 0.0, u * x, v * x, x],
                [0.0, 0.0, 0.0, -u, -v, -1.0, u * y, v * y, y],
            ];
            for r in rows {
                let r = SMatrix::<f64, 9, 1>::from(r);
                ata += r * r.transpose();
            }
        }
        // Bounded, distinct points normalize to finite rows; the eigen solver is iterative and
        // must never see a NaN.
        if !ata.iter().all(|x| x.is_finite()) {
            return Err(CalibrationError::Degenerate);
        }
        let eig = ata.symmetric_eigen();
        let (k, smallest) =
            eig.eigenvalues
                .iter()
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |best, (i, &e)| if e < best.1 { (i, e) } else { best },
                );
        let second = eig
            .eigenvalues
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != k)
            .map(|(_, &e)| e)
            .fold(f64::INFINITY, f64::min);
        if !(second > 1e-12 * eig.eigenvalues.amax()) || !smallest.is_finite() {
            return Err(collinear_triple(points).unwrap_or(CalibrationError::Degenerate));
        }
        let h = eig.eigenvectors.column(k);
        let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
        let tw_inv = tw.try_inverse().ok_or(CalibrationError::Degenerate)?;
        let mut pixel_to_workspace = tw_inv * hn * tp;
        pixel_to_workspace /= pixel_to_workspace[(2, 2)];
        Self::from_homography(pixel_to_workspace, points.to_vec())
    }

    /// A calibration from a known homography (pixel → workspace): finite and invertible.
    pub fn from_homography(
        pixel_to_workspace: Matrix3<f64>,
        points: Vec<PointPair>,
    ) -> Result<Self, CalibrationError> {
        let finite = |m: &Matrix3<f64>| m.iter().all(|x| x.is_finite());
        if !finite(&pixel_to_workspace) {
            return Err(CalibrationError::Singular);
        }
        let workspace_to_pixel = pixel_to_workspace
            .try_inverse()
            .filter(finite)
            .ok_or(CalibrationError::Singular)?;
        Ok(Self {
            pixel_to_workspace,
            workspace_to_pixel,
            points,
        })
    }

    /// The view of the simulated camera: image centre sees `center` (m), `pixels_per_m` scale,
    /// v pointing down (−y). Records the four image corners as its point pairs.
    ///
    /// Sizes are 1 to [`crate::MAX_IMAGE_SIDE_PX`] pixels, the scale within
    /// [`crate::limits::PIXELS_PER_M`], the centre within [`crate::limits::VIEW_CENTER_M`]; the
    /// error names the setting as a scenario's `[camera]` section spells it.
    pub fn for_view(
        width: u32,
        height: u32,
        center: [f64; 2],
        pixels_per_m: f64,
    ) -> Result<Self, ConfigError> {
        check_side("width_px", width)?;
        check_side("height_px", height)?;
        for c in center {
            check_range("view_center_m", c, &VIEW_CENTER_M, "m")?;
        }
        check_range("pixels_per_m", pixels_per_m, &PIXELS_PER_M, "px/m")?;
        let (cu, cv) = (width as f64 / 2.0, height as f64 / 2.0);
        let s = 1.0 / pixels_per_m;
        let h = Matrix3::new(
            s,
            0.0,
            center[0] - s * cu,
            0.0,
            -s,
            center[1] + s * cv,
            0.0,
            0.0,
            1.0,
        );
        // Within those ranges the scale's inverse and the centre are finite, so H (upper
        // triangular, diagonal s, −s, 1) is invertible.
        let mut calibration = Self::from_homography(h, Vec::new()).map_err(|e| ConfigError {
            key: "pixels_per_m",
            value: pixels_per_m.to_string(),
            expected: e.to_string(),
        })?;
        calibration.points = [
            [0.0, 0.0],
            [width as f64, 0.0],
            [width as f64, height as f64],
            [0.0, height as f64],
        ]
        .into_iter()
        .map(|pixel| PointPair {
            pixel,
            workspace: calibration.to_workspace(pixel),
        })
        .collect();
        Ok(calibration)
    }

    /// Workspace point (m) seen at pixel `p`.
    pub fn to_workspace(&self, p: [f64; 2]) -> [f64; 2] {
        apply(&self.pixel_to_workspace, p)
    }

    /// Pixel where workspace point `w` (m) appears.
    pub fn to_pixel(&self, w: [f64; 2]) -> [f64; 2] {
        apply(&self.workspace_to_pixel, w)
    }

    /// Reads a calibration TOML (at most [`MAX_FILE_BYTES`]): `homography` (3 × 3, pixel →
    /// workspace) and/or `[[points]]`.
    pub fn load(path: &Path) -> Result<Self, VisionError> {
        let error = |message: String| VisionError::Calibration {
            file: path.into(),
            line: None,
            message,
        };
        let size = std::fs::metadata(path)
            .map_err(|e| error(format!("cannot read: {e}")))?
            .len();
        if size > MAX_FILE_BYTES {
            return Err(error(format!(
                "the file has {size} bytes; a calibration has at most {MAX_FILE_BYTES}"
            )));
        }
        let text = std::fs::read_to_string(path).map_err(|e| error(format!("cannot read: {e}")))?;
        Self::parse(&text, path)
    }

    /// Parses a calibration TOML; `path` names it in errors, which carry the line.
    pub fn parse(text: &str, path: &Path) -> Result<Self, VisionError> {
        let error = |line: usize, message: String| VisionError::Calibration {
            file: path.into(),
            line: Some(line),
            message,
        };
        let line_at = |offset: usize| {
            let end = offset.min(text.len());
            text.as_bytes()[..end]
                .iter()
                .filter(|&&b| b == b'\n')
                .count()
                + 1
        };
        let file: CalibrationFile = toml::from_str(text).map_err(|e| {
            error(
                e.span().map_or(1, |s| line_at(s.start)),
                e.message().trim().to_string(),
            )
        })?;
        let points: Vec<PointPair> = file.points.iter().map(|p| *p.get_ref()).collect();
        let point_line = |i: usize| line_at(file.points[i].span().start);
        if let Some(rows) = &file.homography {
            let line = line_at(rows.span().start);
            let h = rows.get_ref();
            if h.len() != 3 || h.iter().any(|r| r.len() != 3) {
                let shape: Vec<String> = h.iter().map(|r| r.len().to_string()).collect();
                return Err(error(
                    line,
                    format!(
                        "`homography` must be 3 rows of 3 numbers (pixel → workspace); got {} row(s) of [{}]",
                        h.len(),
                        shape.join(", ")
                    ),
                ));
            }
            let m = Matrix3::from_fn(|r, c| h[r][c]);
            return Self::from_homography(m, points)
                .map_err(|e| error(line, format!("`homography`: {e}")));
        }
        Self::from_points(&points).map_err(|e| {
            let line = match &e {
                _ if points.is_empty() => 1,
                CalibrationError::OutOfRange { pair } => point_line(*pair),
                CalibrationError::Duplicate { second, .. } => point_line(*second),
                CalibrationError::Collinear { pairs, .. } => point_line(pairs[2]),
                CalibrationError::TooManyPoints { .. } => point_line(MAX_POINT_PAIRS),
                _ => point_line(points.len() - 1),
            };
            let message = if points.is_empty() {
                "no `homography` and no `[[points]]`: expected a 3 × 3 `homography` or at least 4 point pairs".to_string()
            } else {
                e.to_string()
            };
            error(line, message)
        })
    }

    /// The calibration as TOML.
    pub fn to_toml(&self) -> String {
        let h = self.pixel_to_workspace;
        let file = CalibrationOut {
            homography: [
                [h[(0, 0)], h[(0, 1)], h[(0, 2)]],
                [h[(1, 0)], h[(1, 1)], h[(1, 2)]],
                [h[(2, 0)], h[(2, 1)], h[(2, 2)]],
            ],
            points: &self.points,
        };
        format!(
            "# telesync camera calibration: the homography maps a pixel [u, v, 1] (u right, v down)\n# to the workspace point [x, y, w] (m, divide by w); the point pairs it came from follow.\n{}",
            toml::to_string(&file).expect("a calibration serializes")
        )
    }
}
