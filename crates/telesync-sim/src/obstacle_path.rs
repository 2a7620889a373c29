//! Obstacles: disks moving along timed waypoints, eased between them.

use nalgebra::Vector3;

use crate::operator::ease;

/// A disk obstacle and its scripted path.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptedObstacle {
    /// Radius (m).
    pub radius: f64,
    /// Waypoints (t in s, position in m), times strictly increasing. Held before the first and
    /// after the last; smoothstep-eased between consecutive waypoints.
    pub waypoints: Vec<(f64, Vector3<f64>)>,
}

impl ScriptedObstacle {
    /// Position at time t (m).
    pub fn position(&self, t: f64) -> Vector3<f64> {
        let w = &self.waypoints;
        if t <= w[0].0 {
            return w[0].1;
        }
        for pair in w.windows(2) {
            let ((t0, p0), (t1, p1)) = (pair[0], pair[1]);
            if t < t1 {
                return p0 + (p1 - p0) * ease((t - t0) / (t1 - t0));
            }
        }
        w[w.len() - 1].1
    }

    /// The closest the obstacle's centre comes to `point` when sampled every `dt` (s, m).
    pub fn closest_approach(&self, point: &Vector3<f64>, end: f64, dt: f64) -> (f64, f64) {
        let mut best = (f64::INFINITY, 0.0);
        let mut t = 0.0;
        while t <= end {
            let d = (self.position(t) - point).norm();
            if d < best.0 {
                best = (d, t);
            }
            t += dt;
        }
        best
    }
}
