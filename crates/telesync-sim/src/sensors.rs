//! Sensors: joint encoders sampled at the control rate, and the obstacle camera's frames.
//!
//! The camera abstraction ([`ObstacleCamera`], [`SceneView`]) and the true-position camera live
//! in `telesync_core::sensing`, shared with `telesync-vision`; a camera's settings and the
//! camera they describe are `telesync-vision`'s [`CameraConfig`]. Both are re-exported here.

use std::collections::VecDeque;

use nalgebra::DVector;
use telesync_core::control::ObstacleObservation;
use telesync_core::rng::SplitMix64;
pub use telesync_core::sensing::{ObstacleCamera, SceneView, TruePositionCamera};
pub use telesync_vision::{CameraConfig, CameraMode};

use crate::stats::Gaussian;

/// Joint encoders: optional quantization (counts per revolution) and Gaussian noise (rad).
#[derive(Debug, Clone)]
pub struct Encoders {
    pub counts_per_rev: u32,
    pub noise: f64,
    gaussian: Gaussian,
    reading: DVector<f64>,
}

impl Encoders {
    pub fn new(n: usize, counts_per_rev: u32, noise: f64, seed: u64) -> Self {
        Self {
            counts_per_rev,
            noise,
            gaussian: Gaussian::new(seed),
            reading: DVector::zeros(n),
        }
    }

    /// Samples the true joint positions.
    pub fn read(&mut self, q: &DVector<f64>) -> &[f64] {
        let step = if self.counts_per_rev > 0 {
            2.0 * std::f64::consts::PI / self.counts_per_rev as f64
        } else {
            0.0
        };
        for i in 0..q.len() {
            let mut x = q[i];
            if step > 0.0 {
                x = (x / step).round() * step;
            }
            if self.noise > 0.0 {
                x += self.noise * self.gaussian.sample();
            }
            self.reading[i] = x;
        }
        self.reading.as_slice()
    }
}

/// Frames at a fixed rate, each delivered after a latency and held until the next arrives; each
/// frame is lost with probability `drop_probability` (a seeded draw per frame), and the
/// controller then keeps the frame it last got.
#[derive(Debug, Clone)]
pub struct FrameSchedule {
    pub rate_hz: f64,
    pub latency: f64,
    pub drop_probability: f64,
    drops: SplitMix64,
    /// Frames lost so far.
    pub dropped: u64,
    next_frame: u64,
    in_flight: VecDeque<(f64, Vec<ObstacleObservation>)>,
    spare: Vec<Vec<ObstacleObservation>>,
    /// The observations the controller currently holds.
    pub held: Vec<ObstacleObservation>,
}

impl FrameSchedule {
    pub fn new(rate_hz: f64, latency: f64) -> Self {
        Self {
            rate_hz,
            latency,
            drop_probability: 0.0,
            drops: SplitMix64::new(0),
            dropped: 0,
            next_frame: 0,
            in_flight: VecDeque::with_capacity(8),
            spare: Vec::new(),
            held: Vec::with_capacity(8),
        }
    }

    /// Loses each frame with probability `probability` (0 ≤ p < 1), drawn from `seed`.
    pub fn with_drops(mut self, probability: f64, seed: u64) -> Self {
        self.drop_probability = probability;
        self.drops = SplitMix64::new(seed);
        self
    }

    /// Time of the next frame to capture (s).
    pub fn next_frame_time(&self) -> f64 {
        self.next_frame as f64 / self.rate_hz
    }

    /// Whether a frame is due at time t.
    pub fn frame_due(&self, t: f64) -> bool {
        t + 1e-9 >= self.next_frame_time()
    }

    /// Captures a frame with `camera` (call when [`FrameSchedule::frame_due`]).
    pub fn capture(
        &mut self,
        camera: &mut dyn ObstacleCamera,
        scene: &SceneView,
    ) -> Result<(), String> {
        let mut frame = self.spare.pop().unwrap_or_default();
        camera.capture(scene, &mut frame)?;
        self.next_frame += 1;
        if self.drop_probability > 0.0 && self.drops.uniform(0.0, 1.0) < self.drop_probability {
            self.dropped += 1;
            self.spare.push(frame);
            return Ok(());
        }
        self.in_flight.push_back((scene.time + self.latency, frame));
        Ok(())
    }

    /// Delivers the frames whose latency has passed at time t; the newest becomes `held`.
    pub fn deliver(&mut self, t: f64) {
        while self
            .in_flight
            .front()
            .is_some_and(|(ready, _)| *ready <= t + 1e-9)
        {
            let (_, frame) = self.in_flight.pop_front().unwrap();
            let old = std::mem::replace(&mut self.held, frame);
            self.spare.push(old);
        }
    }
}
