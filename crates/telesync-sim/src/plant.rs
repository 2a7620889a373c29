//! The simulated slave: its own state, apart from the controller's model of it.

use nalgebra::DVector;
use telesync_core::dynamics::{articulated_body_forward_dynamics, forward_dynamics};
use telesync_core::integrate::{rk4_step, Rk4Stages};
use telesync_core::{ModelError, RobotData, RobotModel};

/// The plant: q̈ = M⁻¹(τ − C q̇ − B q̇ − G) of its URDF model (rotor inertia included),
/// integrated with classical RK4 over `substeps` steps per control period, τ held constant.
/// q̈ comes from the articulated-body algorithm (O(n), no mass matrix formed) for planar chains
/// (in planar spatial algebra: 1.5 k instructions a call for the paper's slave, 2.9 k by the
/// mass matrix) and for chains whose joint frames are only shifted from their parents' (13 %
/// fewer instructions than the mass matrix's path), from the mass matrix and its Cholesky factor
/// otherwise (with rotated joint frames, as the Panda's, the articulated inertias' rotations made
/// it slower: 2.1 µs against 1.4 µs a call).
#[derive(Debug, Clone)]
pub struct Plant {
    model: RobotModel,
    data: RobotData<f64>,
    /// Joint positions (n).
    pub q: DVector<f64>,
    /// Joint velocities (n).
    pub v: DVector<f64>,
    stages: Rk4Stages,
    /// Whether q̈ comes from the articulated-body algorithm (see above).
    articulated: bool,
}

impl Plant {
    /// A plant at rest at `q0`.
    pub fn new(model: RobotModel, q0: &[f64]) -> Self {
        let n = model.dof();
        let z = DVector::zeros(n);
        let articulated = model.is_planar()
            || model
                .joints
                .iter()
                .all(|joint| joint.origin_rotation_is_identity());
        Self {
            data: RobotData::new(&model),
            model,
            q: DVector::from_column_slice(q0),
            v: z,
            stages: Rk4Stages::new(n),
            articulated,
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
        let (model, data, articulated) = (&self.model, &mut self.data, self.articulated);
        for _ in 0..substeps {
            rk4_step(
                self.q.as_mut_slice(),
                self.v.as_mut_slice(),
                &mut self.stages,
                h,
                |q, v, qdd| {
                    if articulated {
                        articulated_body_forward_dynamics(model, data, q, v, tau)?;
                    } else {
                        forward_dynamics(model, data, q, v, tau)?;
                    }
                    qdd.copy_from_slice(data.qdd.as_slice());
                    Ok(())
                },
            )?;
        }
        Ok(())
    }
}
