//! An obstacle's velocity from its camera frames: the least-squares slope of its positions over
//! the frames of the last `window` seconds.
//!
//! With a position noise σ, the slope over N frames spaced Δ has the noise
//! σ √(12 / (N (N² − 1))) / Δ, against √2 σ / Δ for the difference of the last two frames (half
//! of it at N = 3, a 0.2 s window at 10 Hz); in exchange it lags a change of velocity by about
//! half the window (`docs/decisions.md` gives the choice of the window).
//!
//! Frames are matched to an obstacle by their order in the observation list (as the paper's
//! controller does); an estimate faster than `max_speed` (a mismatched pair) is scaled down to it.

use nalgebra::Vector3;

/// Frames kept per obstacle: enough for a window of 0.7 s at 10 Hz.
pub const TRACK_FRAMES: usize = 8;

/// The recent frames of one obstacle and their velocity.
#[derive(Debug, Clone, Copy)]
pub struct ObstacleTrack {
    /// (stamp (s), centre (m)), oldest first; `len` of them in use.
    frames: [(f64, Vector3<f64>); TRACK_FRAMES],
    len: usize,
    /// Least-squares velocity of the frames within the window (m/s).
    pub velocity: Vector3<f64>,
}

impl ObstacleTrack {
    /// A track with one frame, at rest.
    pub fn new(stamp: f64, position: Vector3<f64>) -> Self {
        let mut frames = [(0.0, Vector3::zeros()); TRACK_FRAMES];
        frames[0] = (stamp, position);
        Self {
            frames,
            len: 1,
            velocity: Vector3::zeros(),
        }
    }

    /// Stamp of the newest frame (s).
    pub fn newest_stamp(&self) -> f64 {
        self.frames[self.len - 1].0
    }

    /// Adds a frame newer than the newest (older or equal stamps are ignored) and re-estimates
    /// the velocity over the frames no older than `window` (s) before it, capped at `max_speed`
    /// (m/s).
    pub fn push(&mut self, stamp: f64, position: Vector3<f64>, window: f64, max_speed: f64) {
        if stamp <= self.newest_stamp() {
            return;
        }
        if self.len == TRACK_FRAMES {
            self.frames.copy_within(1.., 0);
            self.len -= 1;
        }
        self.frames[self.len] = (stamp, position);
        self.len += 1;
        let recent = &self.frames[..self.len];
        let first = recent
            .iter()
            .position(|(t, _)| *t >= stamp - window)
            .unwrap_or(self.len - 1);
        self.velocity = slope(&recent[first..]);
        let speed = self.velocity.norm();
        if speed > max_speed {
            self.velocity *= max_speed / speed;
        }
    }
}

/// The least-squares slope of the positions against their stamps (zero for fewer than two
/// frames or frames at one stamp).
fn slope(frames: &[(f64, Vector3<f64>)]) -> Vector3<f64> {
    let n = frames.len() as f64;
    if frames.len() < 2 {
        return Vector3::zeros();
    }
    let mean_t = frames.iter().map(|(t, _)| t).sum::<f64>() / n;
    let mean_p = frames.iter().map(|(_, p)| p).sum::<Vector3<f64>>() / n;
    let mut spread = 0.0;
    let mut covariance = Vector3::zeros();
    for (t, p) in frames {
        let dt = t - mean_t;
        spread += dt * dt;
        covariance += (p - mean_p) * dt;
    }
    if spread > 0.0 {
        covariance / spread
    } else {
        Vector3::zeros()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_steady_motion_is_its_slope_and_a_lost_frame_does_not_change_it() {
        let v = Vector3::new(0.2, -0.1, 0.0);
        let start = Vector3::new(0.3, -0.2, 0.0);
        let mut track = ObstacleTrack::new(0.0, start);
        for k in [1, 2, 4, 5] {
            let t = 0.1 * k as f64;
            track.push(t, start + v * t, 0.5, 1.0);
        }
        assert!((track.velocity - v).norm() < 1e-12, "{}", track.velocity);
    }

    #[test]
    fn the_window_forgets_an_earlier_motion_and_the_cap_holds() {
        let mut track = ObstacleTrack::new(0.0, Vector3::zeros());
        // Moving at 0.3 m/s for 0.5 s, then at rest for 0.6 s.
        let mut p = Vector3::zeros();
        for k in 1..=11 {
            if k <= 5 {
                p.x += 0.03;
            }
            track.push(0.1 * k as f64, p, 0.5, 1.0);
        }
        assert!(track.velocity.norm() < 1e-12, "{}", track.velocity);
        track.push(1.2, p + Vector3::new(1.0, 0.0, 0.0), 0.5, 1.0);
        assert!((track.velocity.norm() - 1.0).abs() < 1e-12);
    }
}
