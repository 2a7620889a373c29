//! The simulated slave: its own state, apart from the controller's model of it.

use nalgebra::DVector;
use telesync_core::dynamics::planar_chain::PlanarArticulatedBody;
use telesync_core::dynamics::{articulated_body_forward_dynamics, forward_dynamics};
use telesync_core::integrate::{rk4_step, rk4_step_fixed, Rk4Stages};
use telesync_core::{ModelError, RobotData, RobotModel};

/// The plant: q̈ = M⁻¹(τ − C q̇ − B q̇ − G) of its URDF model (rotor inertia included),
/// integrated with classical RK4 over `substeps` steps per control period, τ held constant.
/// q̈ comes from the articulated-body algorithm (O(n), no mass matrix formed) for planar chains
/// (in planar spatial algebra: 1.5 k instructions a call for the paper's slave, 2.9 k by the
/// mass matrix) and for chains whose joint frames are only shifted from their parents' (13 %
/// fewer instructions than the mass matrix's path), from the mass matrix and its Cholesky factor
/// otherwise (with rotated joint frames, as the Panda's, the articulated inertias' rotations made
/// it slower: 2.1 µs against 1.4 µs a call). Planar chains of 2 to 4 joints run the planar kernel
/// on the stack with the model's constants gathered once ([`PlanarArticulatedBody`]) and RK4's
/// stages on the stack: the same numbers, in fewer instructions.
#[derive(Debug, Clone)]
pub struct Plant {
    model: RobotModel,
    data: RobotData<f64>,
    /// Joint positions (n).
    pub q: DVector<f64>,
    /// Joint velocities (n).
    pub v: DVector<f64>,
    stages: Rk4Stages,
    kernel: Kernel,
}

/// Where the plant's q̈ comes from (see [`Plant`]).
#[derive(Debug, Clone)]
enum Kernel {
    Planar2(PlanarArticulatedBody<2>),
    Planar3(PlanarArticulatedBody<3>),
    Planar4(PlanarArticulatedBody<4>),
    /// The articulated-body algorithm on [`RobotData`].
    Articulated,
    /// The mass matrix and its Cholesky factor.
    MassMatrix,
}

impl Kernel {
    fn of(model: &RobotModel) -> Self {
        if let Some(kernel) = PlanarArticulatedBody::of(model) {
            Self::Planar2(kernel)
        } else if let Some(kernel) = PlanarArticulatedBody::of(model) {
            Self::Planar3(kernel)
        } else if let Some(kernel) = PlanarArticulatedBody::of(model) {
            Self::Planar4(kernel)
        } else if model.is_planar()
            || model
                .joints
                .iter()
                .all(|joint| joint.origin_rotation_is_identity())
        {
            Self::Articulated
        } else {
            Self::MassMatrix
        }
    }
}

impl Plant {
    /// A plant at rest at `q0`.
    pub fn new(model: RobotModel, q0: &[f64]) -> Self {
        let n = model.dof();
        Self {
            data: RobotData::new(&model),
            kernel: Kernel::of(&model),
            model,
            q: DVector::from_column_slice(q0),
            v: DVector::zeros(n),
            stages: Rk4Stages::new(n),
        }
    }

    /// The same plant with q̈ from the articulated-body algorithm on [`RobotData`] even for a
    /// planar chain of 2 to 4 joints: the path the stack kernel is checked against.
    pub fn on_robot_data(mut self) -> Self {
        if matches!(
            self.kernel,
            Kernel::Planar2(_) | Kernel::Planar3(_) | Kernel::Planar4(_)
        ) {
            self.kernel = Kernel::Articulated;
        }
        self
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

    /// Advances by `duration` seconds in `substeps` RK4 steps with the torque `tau` (n) held.
    /// On an error, q and v are those after the last step that succeeded.
    pub fn advance(
        &mut self,
        tau: &[f64],
        duration: f64,
        substeps: usize,
    ) -> Result<(), ModelError> {
        let h = duration / substeps as f64;
        let (q, v) = (&mut self.q, &mut self.v);
        let articulated = match &self.kernel {
            Kernel::Planar2(kernel) => return advance_on_stack(kernel, q, v, tau, h, substeps),
            Kernel::Planar3(kernel) => return advance_on_stack(kernel, q, v, tau, h, substeps),
            Kernel::Planar4(kernel) => return advance_on_stack(kernel, q, v, tau, h, substeps),
            Kernel::Articulated => true,
            Kernel::MassMatrix => false,
        };
        let (model, data) = (&self.model, &mut self.data);
        for _ in 0..substeps {
            rk4_step(
                q.as_mut_slice(),
                v.as_mut_slice(),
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

/// `substeps` RK4 steps of h seconds with the stack kernel of an N-joint planar chain, the state
/// copied in once and out once.
fn advance_on_stack<const N: usize>(
    kernel: &PlanarArticulatedBody<N>,
    q: &mut DVector<f64>,
    v: &mut DVector<f64>,
    tau: &[f64],
    h: f64,
    substeps: usize,
) -> Result<(), ModelError> {
    let on_stack = |x: &[f64]| -> [f64; N] {
        x.try_into()
            .unwrap_or_else(|_| panic!("q, v and τ of {N} joints, got {}", x.len()))
    };
    let (mut q_n, mut v_n, tau) = (
        on_stack(q.as_slice()),
        on_stack(v.as_slice()),
        on_stack(tau),
    );
    let mut result = Ok(());
    for _ in 0..substeps {
        result = rk4_step_fixed(&mut q_n, &mut v_n, h, |q, v| {
            kernel.forward_dynamics(q, v, &tau)
        });
        if result.is_err() {
            break;
        }
    }
    q.copy_from_slice(&q_n);
    v.copy_from_slice(&v_n);
    result
}
