//! The simulated slave: its own state, apart from the controller's model of it.

use nalgebra::DVector;
use telesync_core::dynamics::planar_chain::PlanarArticulatedBody;
use telesync_core::dynamics::{articulated_body_forward_dynamics, forward_dynamics};
use telesync_core::integrate::{rk4_step, rk4_step_fixed, Rk4Stages};
use telesync_core::{ModelError, RobotData, RobotModel};

/// The plant: q̈ = M⁻¹(τ − C q̇ − B q̇ − G) of its URDF model (rotor inertia included),
/// integrated with classical RK4 over `substeps` steps per control period, τ held constant.
/// q̈ comes from the articulated-body algorithm (O(n), no mass matrix formed) for planar chains
/// and for chains whose joint frames are only shifted from their parents', from the mass matrix
/// and its Cholesky factor otherwise (`docs/decisions.md` gives the costs). Planar chains of 2
/// to 4 joints run the planar kernel on the stack ([`PlanarArticulatedBody`], the model's
/// constants gathered once) with RK4's stages on the stack, and the first stage at the tick's q
/// reads the sines and cosines that [`Plant::kinematics`] left there (the same numbers, to the
/// last bit, as computing them again).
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
    /// The joint positions at which [`Plant::data`] holds the kinematics, if it does: RK4's
    /// first stage there reads their sines and cosines rather than computing them again.
    kinematics_q: DVector<f64>,
    kinematics_held: bool,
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
            kinematics_q: DVector::zeros(n),
            kinematics_held: false,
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
        self.kinematics_q.copy_from(&self.q);
        self.kinematics_held = true;
    }

    /// Whether [`Plant::data`] holds the kinematics at the current q: they were computed at
    /// these very q (to the bit) and the plant has not moved since.
    fn kinematics_at_q(&self) -> bool {
        let same = |(a, b): (&f64, &f64)| a.to_bits() == b.to_bits();
        self.kinematics_held && self.q.iter().zip(self.kinematics_q.iter()).all(same)
    }

    /// Advances by `duration` seconds in `substeps` RK4 steps with the torque `tau` (n) held.
    /// A torque of the wrong length or not finite is refused with the plant unmoved; on an error
    /// of the dynamics, q and v are those after the last step that succeeded.
    pub fn advance(
        &mut self,
        tau: &[f64],
        duration: f64,
        substeps: usize,
    ) -> Result<(), ModelError> {
        self.model.check_joint_vector("tau", tau)?;
        let h = duration / substeps as f64;
        let known = self
            .kinematics_at_q()
            .then_some(self.data.sin_cos.as_slice());
        self.kinematics_held = false;
        let (q, v) = (&mut self.q, &mut self.v);
        let step = Steps { tau, h, substeps };
        let articulated = match &self.kernel {
            Kernel::Planar2(kernel) => return step.on_stack(kernel, q, v, known),
            Kernel::Planar3(kernel) => return step.on_stack(kernel, q, v, known),
            Kernel::Planar4(kernel) => return step.on_stack(kernel, q, v, known),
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

/// `substeps` RK4 steps of h seconds with the torque τ held.
struct Steps<'a> {
    tau: &'a [f64],
    h: f64,
    substeps: usize,
}

impl Steps<'_> {
    /// The steps with the stack kernel of an N-joint planar chain, the state copied in once
    /// and out once; the first stage at the joints' (sin q, cos q) if they are `known`.
    fn on_stack<const N: usize>(
        &self,
        kernel: &PlanarArticulatedBody<N>,
        q: &mut DVector<f64>,
        v: &mut DVector<f64>,
        known: Option<&[(f64, f64)]>,
    ) -> Result<(), ModelError> {
        let mut first: Option<[(f64, f64); N]> = known.map(on_stack);
        let (mut q_n, mut v_n) = (on_stack(q.as_slice()), on_stack(v.as_slice()));
        let tau = on_stack(self.tau);
        let mut result = Ok(());
        for _ in 0..self.substeps {
            result = rk4_step_fixed(&mut q_n, &mut v_n, self.h, |q, v| {
                let sin_cos = first.take().unwrap_or_else(|| q.map(f64::sin_cos));
                kernel.forward_dynamics_at(&sin_cos, v, &tau)
            });
            if result.is_err() {
                break;
            }
        }
        q.copy_from_slice(&q_n);
        v.copy_from_slice(&v_n);
        result
    }
}

/// A slice of N joints' values as an array.
fn on_stack<T: Copy, const N: usize>(x: &[T]) -> [T; N] {
    x.try_into()
        .unwrap_or_else(|_| panic!("values of {N} joints, got {}", x.len()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scenario;

    /// The paper's simulated slave (its URDF, rotor inertia and friction included).
    fn paper_plant() -> Plant {
        let setup = Scenario::paper().build().unwrap();
        Plant::new(setup.simulated_slave().clone(), &setup.slave_q0)
    }

    /// How a loop drives the plant between its steps.
    #[derive(Clone, Copy)]
    enum Drive {
        /// Only steps.
        Steps,
        /// The kinematics before each step, as the experiment's loop does.
        Kinematics,
        /// The kinematics, then q moved before the step (they no longer hold at q).
        KinematicsThenMoved,
    }

    /// The state after `ticks` periods of 2 ms in 2 substeps under a torque that swings every
    /// joint, and the first error.
    fn swing(
        mut plant: Plant,
        ticks: usize,
        drive: Drive,
    ) -> (Vec<f64>, Vec<f64>, Option<ModelError>) {
        for k in 0..ticks {
            let t = k as f64 * 0.002;
            let tau = [
                3.0 * (2.0 * t).sin(),
                -1.5 * (3.1 * t).cos(),
                0.4 * (5.3 * t).sin(),
            ];
            match drive {
                Drive::Steps => {}
                Drive::Kinematics => plant.kinematics(),
                Drive::KinematicsThenMoved => {
                    plant.kinematics();
                    plant.q[k % 3] += 1e-4;
                }
            }
            if let Err(e) = plant.advance(&tau, 0.002, 2) {
                return (
                    plant.q.as_slice().to_vec(),
                    plant.v.as_slice().to_vec(),
                    Some(e),
                );
            }
        }
        (
            plant.q.as_slice().to_vec(),
            plant.v.as_slice().to_vec(),
            None,
        )
    }

    #[test]
    fn the_stack_kernel_moves_the_papers_slave_as_the_kernel_on_robot_data() {
        let plant = paper_plant();
        assert!(
            matches!(plant.kernel, Kernel::Planar3(_)),
            "{:?}",
            plant.kernel
        );
        let reference = plant.clone().on_robot_data();
        assert!(matches!(reference.kernel, Kernel::Articulated));
        for drive in [Drive::Steps, Drive::Kinematics, Drive::KinematicsThenMoved] {
            let (q, v, error) = swing(plant.clone(), 5000, drive);
            let (q_ref, v_ref, error_ref) = swing(reference.clone(), 5000, drive);
            assert!(error.is_none() && error_ref.is_none());
            assert!(q.iter().any(|q| q.abs() > 0.5), "the arm moved: {q:?}");
            assert_eq!((q, v), (q_ref, v_ref), "the same state, bit for bit");
        }
    }

    #[test]
    fn a_singular_slave_fails_on_the_stack_as_on_robot_data() {
        let mut model = paper_plant().model;
        let tip = model.joints.len() - 1;
        model.joints[tip].body.mass = 0.0;
        model.joints[tip].body.inertia = nalgebra::Matrix3::zeros();
        model.joints[tip].armature = 0.0;
        let plant = Plant::new(model, &[0.1, 0.2, 0.3]);
        assert!(matches!(plant.kernel, Kernel::Planar3(_)));
        let reference = plant.clone().on_robot_data();
        let (q, v, error) = swing(plant, 3, Drive::Kinematics);
        let (q_ref, v_ref, error_ref) = swing(reference, 3, Drive::Kinematics);
        assert!(
            matches!(
                error,
                Some(ModelError::NotPositiveDefinite { index: 2, .. })
            ),
            "{error:?}"
        );
        assert_eq!((q, v, error), (q_ref, v_ref, error_ref));
    }

    /// A torque of the wrong length or with a non-finite entry is a named error on every path,
    /// and the plant does not move.
    #[test]
    fn a_bad_torque_is_refused_and_moves_nothing() {
        for plant in [paper_plant(), paper_plant().on_robot_data()] {
            let mut moved = plant.clone();
            let short = moved.advance(&[1.0, 2.0], 0.002, 2);
            assert!(
                matches!(
                    short,
                    Err(ModelError::SizeMismatch {
                        what: "tau",
                        given: 2,
                        required: 3
                    })
                ),
                "{short:?}"
            );
            let not_finite = moved.advance(&[1.0, f64::NAN, 0.0], 0.002, 2);
            assert!(
                matches!(
                    not_finite,
                    Err(ModelError::NonFinite {
                        what: "tau",
                        index: 1,
                        ..
                    })
                ),
                "{not_finite:?}"
            );
            assert_eq!((&moved.q, &moved.v), (&plant.q, &plant.v));
        }
    }
}
