//! Obstacles as the controller sees them, and the link geometry around them.

use nalgebra::Vector3;

/// Obstacles held per step; more are ignored beyond this many (preallocated).
pub const MAX_OBSTACLES: usize = 32;

pub use crate::sensing::ObstacleObservation;

/// The closest point to `p` of the segment from `a` to `b` (m); `a` for a point-like segment.
pub fn closest_point_on_segment(
    p: &Vector3<f64>,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
) -> Vector3<f64> {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    a + ab * t
}

/// Distance (m) from point `p` to the segment from `a` to `b`.
pub fn segment_distance(p: &Vector3<f64>, a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    (p - closest_point_on_segment(p, a, b)).norm()
}

/// Copies into `usable` (cleared first) the observations with finite position, radius and
/// stamp, at most [`super::MAX_OBSTACLES`] (the controllers preallocate
/// `usable` for that many); returns how many were rejected and the age (s) at `time` of the oldest kept.
pub(crate) fn select_usable(
    time: f64,
    observations: &[ObstacleObservation],
    usable: &mut Vec<ObstacleObservation>,
) -> (usize, f64) {
    usable.clear();
    let mut rejected = 0;
    let mut oldest: f64 = 0.0;
    for o in observations {
        let finite =
            o.position.iter().all(|x| x.is_finite()) && o.radius.is_finite() && o.stamp.is_finite();
        if finite && usable.len() < MAX_OBSTACLES {
            oldest = oldest.max(time - o.stamp);
            usable.push(*o);
        } else {
            rejected += 1;
        }
    }
    (rejected, oldest)
}
