//! What an obstacle camera sees and what it reports, for the simulator and real cameras alike.
//!
//! An [`ObstacleCamera`] turns one frame of a [`SceneView`] (the true obstacles and the slave's
//! links at the frame time) into [`ObstacleObservation`]s stamped with that time. The simulator
//! schedules the frames; the vision pipeline and [`TruePositionCamera`] are two cameras.
//! [`Gaussian`] is the seeded noise source both use, so that a run is reproducible from its seed.
//!
//! No I/O here: a camera that reads real frames lives in its own crate and implements the trait.

use nalgebra::Vector3;

use crate::rng::SplitMix64;

/// One obstacle position as the camera last measured it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleObservation {
    /// Centre in the slave's world frame (m).
    pub position: Vector3<f64>,
    /// Radius of the obstacle (m), for clearances.
    pub radius: f64,
    /// Time of the camera frame that saw it (s).
    pub stamp: f64,
}

/// What the camera looks at: the true obstacles and the slave's links.
#[derive(Debug, Clone, Copy)]
pub struct SceneView<'a> {
    /// Time of the frame (s).
    pub time: f64,
    /// Obstacle centres (m) and radii (m).
    pub obstacles: &'a [(Vector3<f64>, f64)],
    /// Link segments of the slave (start, end) in its world frame (m).
    pub links: &'a [(Vector3<f64>, Vector3<f64>)],
    /// Half-width of the links (m).
    pub link_radius: f64,
}

/// A camera that turns a scene into obstacle observations stamped with the frame time.
pub trait ObstacleCamera {
    /// Short name for logs and summaries.
    fn name(&self) -> &str;
    /// Measures the obstacles of one frame into `out` (cleared first).
    fn capture(
        &mut self,
        scene: &SceneView,
        out: &mut Vec<ObstacleObservation>,
    ) -> Result<(), String>;
}

/// Seeded standard normal deviates: Box–Muller on SplitMix64 uniforms.
///
/// With u₁ ∈ (0, 1] and u₂ ∈ [0, 1) uniform, r = √(−2 ln u₁) and θ = 2π u₂ give two independent
/// N(0, 1) deviates r cos θ and r sin θ; the second is kept for the next call.
#[derive(Debug, Clone)]
pub struct Gaussian {
    rng: SplitMix64,
    spare: Option<f64>,
}

impl Gaussian {
    pub fn new(seed: u64) -> Self {
        Self {
            rng: SplitMix64::new(seed),
            spare: None,
        }
    }

    /// A standard normal deviate.
    pub fn sample(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = self.rng.uniform(f64::MIN_POSITIVE, 1.0);
        let u2 = self.rng.uniform(0.0, 1.0);
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// The obstacles' true positions, with optional Gaussian noise (m): the camera before vision.
#[derive(Debug, Clone)]
pub struct TruePositionCamera {
    /// Standard deviation of the noise on x and y (m).
    pub noise: f64,
    gaussian: Gaussian,
}

impl TruePositionCamera {
    pub fn new(noise: f64, seed: u64) -> Self {
        Self {
            noise,
            gaussian: Gaussian::new(seed),
        }
    }
}

impl ObstacleCamera for TruePositionCamera {
    fn name(&self) -> &str {
        "true_position"
    }

    fn capture(
        &mut self,
        scene: &SceneView,
        out: &mut Vec<ObstacleObservation>,
    ) -> Result<(), String> {
        out.clear();
        for &(p, radius) in scene.obstacles {
            let mut position = p;
            if self.noise > 0.0 {
                position.x += self.noise * self.gaussian.sample();
                position.y += self.noise * self.gaussian.sample();
            }
            out.push(ObstacleObservation {
                position,
                radius,
                stamp: scene.time,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_source_is_standard_normal_and_reproducible() {
        let n = 200_000;
        let mut g = Gaussian::new(7);
        let samples: Vec<f64> = (0..n).map(|_| g.sample()).collect();
        let mean = samples.iter().sum::<f64>() / n as f64;
        let var = samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        // Standard errors: 1/√n ≈ 0.0022 for the mean, √(2/n) ≈ 0.0032 for the variance.
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.015, "variance {var}");
        let within_one = samples.iter().filter(|x| x.abs() < 1.0).count() as f64 / n as f64;
        assert!(
            (within_one - 0.6827).abs() < 0.005,
            "P(|x| < 1) = {within_one}"
        );
        let mut again = Gaussian::new(7);
        assert!(samples[..10].iter().all(|&x| x == again.sample()));
    }

    #[test]
    fn the_true_position_camera_reports_the_scene_at_its_time() {
        let obstacles = [(Vector3::new(0.1, -0.2, 0.0), 0.02)];
        let scene = SceneView {
            time: 1.5,
            obstacles: &obstacles,
            links: &[],
            link_radius: 0.01,
        };
        let mut out = vec![ObstacleObservation {
            position: Vector3::zeros(),
            radius: 1.0,
            stamp: 0.0,
        }];
        TruePositionCamera::new(0.0, 1)
            .capture(&scene, &mut out)
            .unwrap();
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].position, obstacles[0].0);
        assert_eq!((out[0].radius, out[0].stamp), (0.02, 1.5));
    }
}
