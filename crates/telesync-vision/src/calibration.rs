//! Planar homography calibration between image pixels and the workspace plane.

use std::path::Path;

use nalgebra::{Matrix3, SMatrix, Vector3};
use serde::{Deserialize, Serialize};

use crate::VisionError;

/// One correspondence: a pixel (u right, v down, pixel centres at half-integers) and the
/// workspace point it sees (m, the slave's x-y plane).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointPair {
    pub pixel: [f64; 2],
    pub workspace: [f64; 2],
}

/// The homography H with [x, y, w]ᵀ ∝ H [u, v, 1]ᵀ, and the pairs it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    pub pixel_to_workspace: Matrix3<f64>,
    pub workspace_to_pixel: Matrix3<f64>,
    pub points: Vec<PointPair>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct CalibrationFile {
    /// Pixel → workspace, row by row; estimated from `points` if absent.
    #[serde(default)]
    homography: Option<[[f64; 3]; 3]>,
    #[serde(default)]
    points: Vec<PointPair>,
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

impl Calibration {
    /// Estimates the homography from four or more pairs (normalized direct linear transform).
    pub fn from_points(points: &[PointPair]) -> Result<Self, String> {
        if points.len() < 4 {
            return Err(format!(
                "a homography needs at least 4 point pairs, got {}",
                points.len()
            ));
        }
        if points
            .iter()
            .any(|p| p.pixel.iter().chain(&p.workspace).any(|x| !x.is_finite()))
        {
            return Err("a point pair has a non-finite coordinate".into());
        }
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
            return Err(
                "the point pairs are degenerate (three or more collinear, or repeated)".into(),
            );
        }
        let h = eig.eigenvectors.column(k);
        let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
        let tw_inv = tw.try_inverse().ok_or("degenerate workspace points")?;
        let mut pixel_to_workspace = tw_inv * hn * tp;
        pixel_to_workspace /= pixel_to_workspace[(2, 2)];
        Self::from_homography(pixel_to_workspace, points.to_vec())
    }

    /// A calibration from a known homography (pixel → workspace).
    pub fn from_homography(
        pixel_to_workspace: Matrix3<f64>,
        points: Vec<PointPair>,
    ) -> Result<Self, String> {
        let workspace_to_pixel = pixel_to_workspace
            .try_inverse()
            .filter(|m| m.iter().all(|x| x.is_finite()))
            .ok_or("the homography is singular")?;
        Ok(Self {
            pixel_to_workspace,
            workspace_to_pixel,
            points,
        })
    }

    /// The view of the simulated camera: image centre sees `center` (m), `pixels_per_m` scale,
    /// v pointing down (−y). Records the four image corners as its point pairs.
    pub fn for_view(width: u32, height: u32, center: [f64; 2], pixels_per_m: f64) -> Self {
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
        let mut calibration = Self::from_homography(h, Vec::new()).expect("a view is invertible");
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
        calibration
    }

    /// Workspace point (m) seen at pixel `p`.
    pub fn to_workspace(&self, p: [f64; 2]) -> [f64; 2] {
        apply(&self.pixel_to_workspace, p)
    }

    /// Pixel where workspace point `w` (m) appears.
    pub fn to_pixel(&self, w: [f64; 2]) -> [f64; 2] {
        apply(&self.workspace_to_pixel, w)
    }

    /// Reads a calibration TOML: `homography` (3 × 3, pixel → workspace) and/or `[[points]]`.
    pub fn load(path: &Path) -> Result<Self, VisionError> {
        let text = std::fs::read_to_string(path).map_err(|e| VisionError::Calibration {
            file: path.into(),
            line: None,
            message: format!("cannot read: {e}"),
        })?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Self, VisionError> {
        let file: CalibrationFile = toml::from_str(text).map_err(|e| VisionError::Calibration {
            file: path.into(),
            line: e.span().map(|s| text[..s.start].matches('\n').count() + 1),
            message: e.message().trim().to_string(),
        })?;
        let bad = |message: String| VisionError::Calibration {
            file: path.into(),
            line: None,
            message,
        };
        match file.homography {
            Some(rows) => {
                let h = Matrix3::from_fn(|r, c| rows[r][c]);
                Self::from_homography(h, file.points).map_err(bad)
            }
            None => Self::from_points(&file.points).map_err(bad),
        }
    }

    /// The calibration as TOML.
    pub fn to_toml(&self) -> String {
        let h = self.pixel_to_workspace;
        let file = CalibrationFile {
            homography: Some([
                [h[(0, 0)], h[(0, 1)], h[(0, 2)]],
                [h[(1, 0)], h[(1, 1)], h[(1, 2)]],
                [h[(2, 0)], h[(2, 1)], h[(2, 2)]],
            ]),
            points: self.points.clone(),
        };
        format!(
            "# telesync camera calibration: the homography maps a pixel [u, v, 1] (u right, v down)\n# to the workspace point [x, y, w] (m, divide by w); the point pairs it came from follow.\n{}",
            toml::to_string(&file).expect("a calibration serializes")
        )
    }
}
