//! The master side: joint readings → eq (17) → scale and offset → the slave's target, and the
//! target's velocity estimated from successive readings.

use nalgebra::Vector3;

use super::ControllerParams;
use crate::Kinematics;

/// X_target = scale · X_M(task axes) + offset (READING.md: scale, then offset).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MasterMap {
    pub axes: [usize; 3],
    pub dim: usize,
    pub scale: f64,
    pub offset: [f64; 3],
}

impl MasterMap {
    pub fn from_params(params: &ControllerParams) -> Self {
        let mut axes = [0; 3];
        let mut offset = [0.0; 3];
        for (k, &a) in params.task_axes.iter().enumerate() {
            axes[k] = a;
            offset[k] = params.master_offset[k];
        }
        Self {
            axes,
            dim: params.task_dim(),
            scale: params.master_scale,
            offset,
        }
    }

    /// The slave's target (first `dim` entries, m) for the master's tool position.
    pub fn target(&self, master_position: &Vector3<f64>) -> [f64; 3] {
        let mut x = [0.0; 3];
        for k in 0..self.dim {
            x[k] = self.scale * master_position[self.axes[k]] + self.offset[k];
        }
        x
    }

    /// The target for master joint readings `q_m`.
    pub fn target_from_joints(&self, master: &dyn Kinematics, q_m: &[f64]) -> [f64; 3] {
        self.target(&master.tool_position(q_m))
    }
}

/// Velocity of the target from successive positions: the backward difference
/// (x_k − x_{k−1}) / (t_k − t_{k−1}) through a first-order low-pass filter of time constant
/// `filter`, discretized by backward Euler: gain dt / (filter + dt) (the exact discretization for
/// a held input would be 1 − e^(−dt/filter); the two agree to first order in dt/filter). Zero
/// until two readings have arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VelocityEstimator {
    pub filter: f64,
    previous: Option<(f64, [f64; 3])>,
    velocity: [f64; 3],
}

impl VelocityEstimator {
    pub fn new(filter: f64) -> Self {
        Self {
            filter,
            previous: None,
            velocity: [0.0; 3],
        }
    }

    /// Takes a reading at time `t` (s) and returns the velocity estimate (m/s).
    pub fn update(&mut self, t: f64, x: &[f64; 3]) -> [f64; 3] {
        if let Some((t0, x0)) = self.previous {
            let dt = t - t0;
            if dt > 0.0 {
                let gain = dt / (self.filter + dt);
                for k in 0..3 {
                    let raw = (x[k] - x0[k]) / dt;
                    self.velocity[k] += gain * (raw - self.velocity[k]);
                }
            }
        }
        self.previous = Some((t, *x));
        self.velocity
    }

    /// The current estimate (m/s).
    pub fn velocity(&self) -> [f64; 3] {
        self.velocity
    }

    /// The last reading taken: its time (s) and position (m); None before the first.
    pub fn previous(&self) -> Option<(f64, [f64; 3])> {
        self.previous
    }

    /// Forgets the history.
    pub fn reset(&mut self) {
        self.previous = None;
        self.velocity = [0.0; 3];
    }
}
