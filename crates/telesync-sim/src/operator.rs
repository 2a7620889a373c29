//! The simulated operator: holds the master still, then writes a text with it.
//!
//! The text is laid out in Hershey's script simplex font, scaled to an x-height and placed in
//! the master's plane (x right, y up) with the left end of its baseline at `origin`. The pen
//! path is the font's strokes in order, joined by straight moves between strokes (a master arm
//! has no pen to lift). The operator holds the initial pose for `hold` seconds, moves to the
//! first point of the text in `approach` seconds (eased), writes the whole path at constant
//! speed until `write_end`, and then holds the last point. The master's joint angles come from
//! its closed-form inverse kinematics, on the simulation side only.

use telesync_core::PantographMaster;

use crate::font::{HersheyFont, BASELINE};

/// A polyline with its cumulative arc length.
#[derive(Debug, Clone)]
pub struct PenPath {
    pub points: Vec<[f64; 2]>,
    pub arc_length: Vec<f64>,
}

impl PenPath {
    fn new(points: Vec<[f64; 2]>) -> Self {
        let mut arc_length = Vec::with_capacity(points.len());
        let mut s = 0.0;
        for (i, p) in points.iter().enumerate() {
            if i > 0 {
                let q = points[i - 1];
                s += ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
            }
            arc_length.push(s);
        }
        Self { points, arc_length }
    }

    pub fn length(&self) -> f64 {
        *self.arc_length.last().unwrap_or(&0.0)
    }

    /// The point at arc length `s` (clamped to the path).
    pub fn at(&self, s: f64) -> [f64; 2] {
        let s = s.clamp(0.0, self.length());
        let i = self
            .arc_length
            .partition_point(|&a| a < s)
            .clamp(1, self.points.len().max(2) - 1);
        if self.points.len() < 2 {
            return self.points[0];
        }
        let (s0, s1) = (self.arc_length[i - 1], self.arc_length[i]);
        let w = if s1 > s0 { (s - s0) / (s1 - s0) } else { 0.0 };
        let (a, b) = (self.points[i - 1], self.points[i]);
        [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])]
    }
}

/// Lays out `text` (m, master plane): x-height `x_height`, baseline starting at `origin`, and,
/// when `width` is given, the letters scaled horizontally so that the text spans that width.
/// Fails naming the first character the font lacks.
pub fn layout(
    font: &HersheyFont,
    text: &str,
    x_height: f64,
    width: Option<f64>,
    origin: [f64; 2],
) -> Result<PenPath, String> {
    let scale = x_height / font.x_height();
    let mut cursor = 0.0;
    let mut points = Vec::new();
    for (position, c) in text.chars().enumerate() {
        let glyph = font.glyph(c).ok_or_else(|| {
            format!(
                "character {c:?} (position {}) is not in the script font",
                position + 1
            )
        })?;
        for stroke in &glyph.strokes {
            for &(x, y) in stroke {
                let px = cursor + x - glyph.left;
                let py = origin[1] - (y - BASELINE) * scale;
                if points.last() != Some(&[px, py]) {
                    points.push([px, py]);
                }
            }
        }
        cursor += glyph.right - glyph.left;
    }
    if points.len() < 2 {
        return Err(format!("the text {text:?} has no strokes to write"));
    }
    // Horizontal placement: font units from the text's left end, to metres.
    let left = points.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let right = points
        .iter()
        .map(|p| p[0])
        .fold(f64::NEG_INFINITY, f64::max);
    let scale_x = match width {
        Some(w) if right > left => w / (right - left),
        _ => scale,
    };
    for p in &mut points {
        p[0] = origin[0] + (p[0] - left) * scale_x;
    }
    Ok(PenPath::new(points))
}

/// Smoothstep easing on [0, 1].
pub fn ease(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

/// The operator's plan: where the master's end effector is at every time.
#[derive(Debug, Clone)]
pub struct Operator {
    pub master: PantographMaster,
    pub start: [f64; 2],
    pub path: PenPath,
    pub hold: f64,
    pub approach: f64,
    pub write_end: f64,
}

impl Operator {
    /// The master's end-effector position (m, plane q1 = 0) at time t.
    pub fn position(&self, t: f64) -> [f64; 2] {
        let write_start = self.hold + self.approach;
        if t <= self.hold {
            self.start
        } else if t < write_start {
            let w = ease((t - self.hold) / self.approach);
            let first = self.path.points[0];
            [
                self.start[0] + w * (first[0] - self.start[0]),
                self.start[1] + w * (first[1] - self.start[1]),
            ]
        } else {
            let u = ((t - write_start) / (self.write_end - write_start)).clamp(0.0, 1.0);
            self.path.at(u * self.path.length())
        }
    }

    /// The master's joint angles at time t, by its inverse kinematics.
    pub fn joints(&self, t: f64) -> Option<[f64; 3]> {
        let p = self.position(t);
        self.master.inverse_planar(p[0], p[1])
    }

    /// Start of the writing (s).
    pub fn write_start(&self) -> f64 {
        self.hold + self.approach
    }
}
