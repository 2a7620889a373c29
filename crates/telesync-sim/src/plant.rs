//! The simulated slave: its own state, apart from the controller's model of it.

use nalgebra::DVector;
use telesync_core::dynamics::forward_dynamics;
use telesync_core::{ModelError, RobotData, RobotModel};

/// Preallocated RK4 stages.
#[derive(Debug, Clone)]
struct Stages {
    q: DVector<f64>,
    v2: DVector<f64>,
    v3: DVector<f64>,
    v4: DVector<f64>,
    k: [DVector<f64>; 4],
}

/// The plant: q̈ = M⁻¹(τ − C q̇ − B q̇ − G) of its URDF model (rotor inertia included),
/// integrated with classical RK4 over `substeps` steps per control period, τ held constant.
#[derive(Debug, Clone)]
pub struct Plant {
    model: RobotModel,
    data: RobotData<f64>,
    /// Joint positions (n).
    pub q: DVector<f64>,
    /// Joint velocities (n).
    pub v: DVector<f64>,
    stages: Stages,
}

fn accel(
    model: &RobotModel,
    data: &mut RobotData<f64>,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &[f64],
    out: &mut DVector<f64>,
) -> Result<(), ModelError> {
    forward_dynamics(model, data, q.as_slice(), v.as_slice(), tau)?;
    out.copy_from(&data.qdd);
    Ok(())
}

impl Plant {
    /// A plant at rest at `q0`.
    pub fn new(model: RobotModel, q0: &[f64]) -> Self {
        let n = model.dof();
        let z = DVector::zeros(n);
        Self {
            data: RobotData::new(&model),
            model,
            q: DVector::from_column_slice(q0),
            v: z.clone(),
            stages: Stages {
                q: z.clone(),
                v2: z.clone(),
                v3: z.clone(),
                v4: z.clone(),
                k: [z.clone(), z.clone(), z.clone(), z],
            },
        }
    }

    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The plant's kinematics buffers (updated by [`Plant::kinematics`]).
    pub fn data(&self) -> &RobotData<f64> {
        &self.data
    }

    /// Forward kinematics at the current state, into [`Plant::data`].
    pub fn kinematics(&mut self) {
        telesync_core::kinematics::forward_kinematics(
            &self.model,
            &mut self.data,
            self.q.as_slice(),
        );
    }

    /// Advances by `duration` seconds in `substeps` RK4 steps with the torque `tau` held.
    pub fn advance(
        &mut self,
        tau: &[f64],
        duration: f64,
        substeps: usize,
    ) -> Result<(), ModelError> {
        let h = duration / substeps as f64;
        let n = self.q.len();
        let s = &mut self.stages;
        for _ in 0..substeps {
            let [k1, k2, k3, k4] = &mut s.k;
            accel(&self.model, &mut self.data, &self.q, &self.v, tau, k1)?;
            for i in 0..n {
                s.q[i] = self.q[i] + 0.5 * h * self.v[i];
                s.v2[i] = self.v[i] + 0.5 * h * k1[i];
            }
            accel(&self.model, &mut self.data, &s.q, &s.v2, tau, k2)?;
            for i in 0..n {
                s.q[i] = self.q[i] + 0.5 * h * s.v2[i];
                s.v3[i] = self.v[i] + 0.5 * h * k2[i];
            }
            accel(&self.model, &mut self.data, &s.q, &s.v3, tau, k3)?;
            for i in 0..n {
                s.q[i] = self.q[i] + h * s.v3[i];
                s.v4[i] = self.v[i] + h * k3[i];
            }
            accel(&self.model, &mut self.data, &s.q, &s.v4, tau, k4)?;
            for i in 0..n {
                self.q[i] += h / 6.0 * (self.v[i] + 2.0 * s.v2[i] + 2.0 * s.v3[i] + s.v4[i]);
                self.v[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        Ok(())
    }
}
