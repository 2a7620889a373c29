//! The closed loop of eq (8), its linearization and its rates along S.
//!
//! ξ = [q, q̇, q_I] (2n + m), ξ̇ = f(ξ, τ_O) = [q̇; M⁻¹(τ_c − N); X_target − h(q)], with τ_c the
//! control law of [`super::control_law`] (the target and its velocity are inputs, held during a
//! linearization). The sensitivity equation needs A = ∂f/∂ξ and B = ∂f/∂τ_O; their only
//! non-trivial blocks are ∂q̈/∂q and ∂q̈/∂q̇. q̈ is defined by the residual
//! r(q, q̇, q̈) = ID(q, q̇, q̈) − τ_c(q, q̇) = 0, so by the implicit-function theorem
//! ∂q̈/∂x = −M⁻¹ ∂r/∂x at fixed q̈: one forward-mode pass of the kinematics, τ_c and ID with dual
//! numbers seeded along q and q̇ ([`super::derivative_passes`]) gives ∂r/∂(q, q̇) exactly; the rest
//! is analytic: ∂q̈/∂q_I = M⁻¹ Jᵀ K_I, ∂q̈/∂τ_O = M⁻¹, ∂q̇_I/∂q = −J.
//!
//! A [`ClosedLoop`] is evaluated in stages, each filling its buffers and returning a token the
//! next stage takes: [`ClosedLoop::kinematics`] → [`AtKinematics`] →
//! [`ClosedLoop::control_torque`] → [`AtTorque`] → [`ClosedLoop::dynamics`] (M, its factor, the
//! bias N, q̈) → [`AtDynamics`] → [`ClosedLoop::linearization`] or
//! [`ClosedLoop::sensitivity_rates`] (the stiff part of A, Ṡ_v and ∇_τO I_a in one pass along S).
//! Every stage after the first takes the same [`OperatingPoint`].

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};

use super::control_law::{
    control_torque, Linearization, OperatingPoint, SensitivityRates, DERIVATIVE_CHUNK, MAX_DOF,
    SENSITIVITY_CHUNK,
};
use super::derivative_passes::{AlongS, ResidualPass};
use super::obstacle::ObstacleObservation;
use super::params::{ControllerParams, ParamError};
use super::planar::PlanarPassAlongS;
use super::step::TaskTarget;
use super::stiff_part::stiff_part;
use crate::cholesky;
use crate::dynamics::forward::{
    fixed_size_mass_matrix_and_bias, forward_dynamics_at_kinematics_with, MassMatrixAndBias,
};
use crate::dynamics::{forward_dynamics_at_kinematics, gravity_at_kinematics};
use crate::kinematics::{forward_kinematics, tool_jacobian};
use crate::scalar::{derivative, seeded, Dual};
use crate::{ModelError, RobotData, RobotModel};

type Chunk = Dual<DERIVATIVE_CHUNK>;

/// [`ClosedLoop::kinematics`] has run: the forward kinematics and the tool Jacobian at q are in
/// [`ClosedLoop::data`].
#[derive(Debug, Clone, Copy)]
#[must_use]
pub struct AtKinematics(());

/// [`ClosedLoop::control_torque`] has run after [`AtKinematics`]: τ_c at the point is in
/// [`ClosedLoop::torque`].
#[derive(Debug, Clone, Copy)]
#[must_use]
pub struct AtTorque(());

/// [`ClosedLoop::dynamics`] has run after [`AtTorque`]: M, its Cholesky factor, the bias
/// N = C q̇ + B q̇ + G and q̈ = M⁻¹ (τ_c − N) at the point are in [`ClosedLoop::data`].
#[derive(Debug, Clone, Copy)]
#[must_use]
pub struct AtDynamics(());

/// The closed-loop model with its preallocated buffers.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    model: RobotModel,
    params: ControllerParams,
    data: RobotData<f64>,
    /// Control torque τ_c of the last evaluation (n).
    pub torque: DVector<f64>,
    residual_jacobian: DMatrix<f64>,
    linearization: Linearization,
    /// The linearization's pass (2n unit directions) and the pass along S.
    unit_pass: ResidualPass<DERIVATIVE_CHUNK>,
    s_pass: SPass,
    rates: SensitivityRates,
    /// M and N at the measured state on the stack, for a planar chain of a fixed size (the
    /// general recursions otherwise).
    measured_dynamics: Option<Arc<dyn MassMatrixAndBias>>,
}

/// Rows of the tool Jacobian on the task axes (m × n).
fn copy_task_jacobian(params: &ControllerParams, data: &RobotData<f64>, out: &mut DMatrix<f64>) {
    let m = params.task_axes.len();
    let jacobian = data.jacobian.as_slice();
    // Column-major storage: entry (k, j) of the m × n task Jacobian, (axis, j) of the 3 × n one.
    for (j, column) in out.as_mut_slice().chunks_exact_mut(m).enumerate() {
        for (entry, &axis) in column.iter_mut().zip(&params.task_axes) {
            *entry = jacobian[axis + 3 * j];
        }
    }
}

impl ClosedLoop {
    /// Builds the closed loop of `model` under `params` (validated).
    pub fn new(model: RobotModel, params: ControllerParams) -> Result<Self, ParamError> {
        let n = model.dof();
        params.validate(n)?;
        if n > MAX_DOF {
            return Err(ParamError {
                name: "model",
                message: format!("{n} joints; the controller handles chains of up to {MAX_DOF}"),
            });
        }
        let m = params.task_dim();
        Ok(Self {
            data: RobotData::new(&model),
            torque: DVector::zeros(n),
            residual_jacobian: DMatrix::zeros(n, 2 * n),
            linearization: Linearization::new(n, m),
            unit_pass: ResidualPass::new(&model, m),
            s_pass: SPass::new(&model, m),
            rates: SensitivityRates::new(n, m),
            measured_dynamics: fixed_size_mass_matrix_and_bias(&model),
            model,
            params,
        })
    }

    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    pub(crate) fn params_mut(&mut self) -> &mut ControllerParams {
        &mut self.params
    }

    /// The f64 kinematics and dynamics buffers of the last evaluation.
    pub fn data(&self) -> &RobotData<f64> {
        &self.data
    }

    /// Forward kinematics and the tool Jacobian at q, into [`ClosedLoop::data`].
    pub fn kinematics(&mut self, q: &[f64]) -> AtKinematics {
        forward_kinematics(&self.model, &mut self.data, q);
        tool_jacobian(&self.model, &mut self.data);
        AtKinematics(())
    }

    /// The control torque τ_c (+ G(q) with gravity compensation) at `point` into
    /// [`ClosedLoop::torque`], at the kinematics of `point.q`.
    pub fn control_torque(&mut self, _: AtKinematics, point: &OperatingPoint) -> AtTorque {
        control_torque(&self.params, &self.data, point, self.torque.as_mut_slice());
        if self.params.gravity_compensation {
            gravity_at_kinematics(&self.model, &mut self.data);
            self.torque += &self.data.tau;
        }
        AtTorque(())
    }

    /// Kinematics, Jacobian and control torque at `point`.
    pub fn evaluate_torque(&mut self, point: &OperatingPoint) -> AtTorque {
        let kinematics = self.kinematics(point.q);
        self.control_torque(kinematics, point)
    }

    /// The closed loop's forward dynamics at `point` under its control torque: M, its Cholesky
    /// factor, N and q̈, into [`ClosedLoop::data`].
    pub fn dynamics(
        &mut self,
        _: AtTorque,
        point: &OperatingPoint,
    ) -> Result<AtDynamics, ModelError> {
        let (q, v, tau) = (point.q, point.v, self.torque.as_slice());
        match &self.measured_dynamics {
            Some(kernel) => {
                forward_dynamics_at_kinematics_with(kernel.as_ref(), &mut self.data, v, tau)?
            }
            None => forward_dynamics_at_kinematics(&self.model, &mut self.data, q, v, tau)?,
        }
        Ok(AtDynamics(()))
    }

    /// ξ̇ = f(ξ, τ_O) into `xi_dot` (2n + m), ξ = [q, q̇, q_I].
    pub fn rate(
        &mut self,
        target: &TaskTarget,
        xi: &[f64],
        tau_o: &[f64],
        xi_dot: &mut [f64],
    ) -> Result<(), ModelError> {
        let n = self.model.dof();
        let (q, rest) = xi.split_at(n);
        let (v, error_integral) = rest.split_at(n);
        let _ = self.evaluate_torque(&OperatingPoint {
            target,
            q,
            v,
            error_integral,
            tau_o,
        });
        forward_dynamics_at_kinematics(&self.model, &mut self.data, q, v, self.torque.as_slice())?;
        xi_dot[..n].copy_from_slice(v);
        xi_dot[n..2 * n].copy_from_slice(self.data.qdd.as_slice());
        for (k, &axis) in self.params.task_axes.iter().enumerate() {
            xi_dot[2 * n + k] = target.position[k] - self.data.tool_position[axis];
        }
        Ok(())
    }

    /// A and B at `point` (see the module documentation), every stage from the kinematics.
    /// Allocation-free.
    pub fn linearize(&mut self, point: &OperatingPoint) -> Result<&Linearization, ModelError> {
        let torque = self.evaluate_torque(point);
        let dynamics = self.dynamics(torque, point)?;
        Ok(self.linearization(dynamics, point))
    }

    /// A and B at `point`, from its dynamics.
    pub fn linearization(&mut self, _: AtDynamics, point: &OperatingPoint) -> &Linearization {
        let (q, v, q_i, tau_o) = (point.q, point.v, point.error_integral, point.tau_o);
        let n = self.model.dof();
        let m = self.params.task_dim();
        let lin = &mut self.linearization;
        lin.qdd.copy_from(&self.data.qdd);
        copy_task_jacobian(&self.params, &self.data, &mut lin.task_jacobian);
        // ∂r/∂(q, q̇) by dual numbers, DERIVATIVE_CHUNK unit directions per pass.
        let pass = &mut self.unit_pass;
        for k in 0..m {
            pass.q_i[k] = Chunk::constant(q_i[k]);
        }
        for j in 0..n {
            pass.qdd[j] = lin.qdd[j];
            pass.tau_o[j] = Chunk::constant(tau_o[j]);
        }
        for start in (0..2 * n).step_by(DERIVATIVE_CHUNK) {
            let window = start..start + DERIVATIVE_CHUNK;
            for j in 0..n {
                let mut eq = [0.0; DERIVATIVE_CHUNK];
                let mut ev = [0.0; DERIVATIVE_CHUNK];
                if window.contains(&j) {
                    eq[j - start] = 1.0;
                }
                if window.contains(&(n + j)) {
                    ev[n + j - start] = 1.0;
                }
                pass.q[j] = seeded(q[j], eq);
                pass.v[j] = seeded(v[j], ev);
            }
            pass.evaluate(&self.model, &self.params, &self.data, point.target);
            for i in 0..n {
                for d in 0..DERIVATIVE_CHUNK.min(2 * n - start) {
                    self.residual_jacobian[(i, start + d)] = -derivative(&pass.residual[i], d);
                }
            }
        }
        // −M⁻¹ ∂r/∂(q, q̇), M⁻¹ Jᵀ K_I and M⁻¹ through the Cholesky factor.
        let l = &self.data.mass_cholesky;
        cholesky::solve_columns_in_place(l, &mut self.residual_jacobian);
        lin.dqdd_dq.copy_from(&self.residual_jacobian.columns(0, n));
        lin.dqdd_dv.copy_from(&self.residual_jacobian.columns(n, n));
        for k in 0..m {
            for j in 0..n {
                lin.dqdd_dqi[(j, k)] = lin.task_jacobian[(k, j)] * self.params.ki[k];
            }
        }
        cholesky::solve_columns_in_place(l, &mut lin.dqdd_dqi);
        lin.dqdd_dtau.fill_with_identity();
        cholesky::solve_columns_in_place(l, &mut lin.dqdd_dtau);
        &self.linearization
    }

    /// The stiff part of A, the velocity rows of Ṡ = A S + B, and ∇_τO I_a at `point`, from its
    /// dynamics, for the sensitivities `s` ((2n + m) × n) and the obstacles `obstacles`.
    ///
    /// One dual-number pass (per [`SENSITIVITY_CHUNK`] or `DERIVATIVE_CHUNK` (8) columns) seeded
    /// with ξ along the columns of S and τ_O along the unit directions differentiates the
    /// inverse-dynamics residual r = ID(q, q̇, q̈) − τ_c and the objective together: the
    /// derivative of q̈ along (S_j, e_j) is −M⁻¹ ∂r·(S_j, e_j), and I_a's derivative part is
    /// ∇_τO I_a. The stiff part is analytic.
    pub fn sensitivity_rates(
        &mut self,
        _: AtDynamics,
        point: &OperatingPoint,
        s: &DMatrix<f64>,
        obstacles: &[ObstacleObservation],
    ) -> &SensitivityRates {
        let rates = &mut self.rates;
        let stiff = &mut rates.stiff;
        stiff.qdd.copy_from(&self.data.qdd);
        copy_task_jacobian(&self.params, &self.data, &mut stiff.task_jacobian);
        stiff_part(&self.model, &self.params, &self.data.mass_cholesky, stiff);
        let along = AlongS {
            model: &self.model,
            params: &self.params,
            data: &self.data,
            s,
            point,
            obstacles,
        };
        self.s_pass.run(&along, rates);
        cholesky::solve_columns_in_place(&self.data.mass_cholesky, &mut rates.rate_v);
        &self.rates
    }
}

/// The buffers of the pass along S: as many columns of S a pass as the chain has joints up to
/// three (no unused directions for the paper's slave; on the stack for a planar chain of three
/// joints, [`PlanarPassAlongS`]), then four, then eight a pass (fewer, wider passes). Each
/// derivative part is computed by its own operations, whatever the width: the widths give the
/// same numbers.
#[derive(Debug, Clone)]
enum SPass {
    Three(Box<ResidualPass<3>>),
    PlanarThree(Box<ResidualPass<3>>, Box<PlanarPassAlongS<3>>),
    Narrow(Box<ResidualPass<SENSITIVITY_CHUNK>>),
    Wide(Box<ResidualPass<DERIVATIVE_CHUNK>>),
}

impl SPass {
    /// The pass for `model` with m task axes.
    fn new(model: &RobotModel, m: usize) -> Self {
        match model.dof() {
            0..=3 => {
                let pass = Box::new(ResidualPass::new(model, m));
                match PlanarPassAlongS::of(model) {
                    Some(planar) => Self::PlanarThree(pass, Box::new(planar)),
                    None => Self::Three(pass),
                }
            }
            n if n <= SENSITIVITY_CHUNK => Self::Narrow(Box::new(ResidualPass::new(model, m))),
            _ => Self::Wide(Box::new(ResidualPass::new(model, m))),
        }
    }

    /// Fills `rates.rate_v` (before the M⁻¹ solve), `rates.gradient` and `rates.objective`:
    /// the planar pass where it applies, the general one on this pass's buffers otherwise.
    fn run(&mut self, along: &AlongS<'_>, rates: &mut SensitivityRates) {
        match self {
            Self::PlanarThree(_, planar) if PlanarPassAlongS::<3>::applies(along.params) => {
                planar.run(along, rates)
            }
            Self::Three(pass) | Self::PlanarThree(pass, _) => along.run(pass, rates),
            Self::Narrow(pass) => along.run(pass, rates),
            Self::Wide(pass) => along.run(pass, rates),
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::control::derivative_passes::tests::turned_planar_chain;
    use crate::robots::paper_slave;

    /// The pass along S at the closed loop's last evaluation.
    fn along_s<'a>(
        closed_loop: &'a ClosedLoop,
        s: &'a DMatrix<f64>,
        point: &'a OperatingPoint<'a>,
        obstacles: &'a [ObstacleObservation],
    ) -> AlongS<'a> {
        AlongS {
            model: closed_loop.model(),
            params: closed_loop.params(),
            data: closed_loop.data(),
            s,
            point,
            obstacles,
        }
    }

    /// The pass along S of a planar chain of three joints on the stack gives the general pass's
    /// I_a bit for bit (the same operations), and its Ṡ_v and ∇I_a to rounding: 1e-13 of the
    /// largest |Ṡ_v|, of the largest |∇I_a| (the tangents of the inverse dynamics, of τ_c and,
    /// at the links' far ends, of I_a are written out by hand there). The paper's slave and a
    /// turned chain, one to three task axes, both obstacle distances, with and without gravity
    /// compensation, at several states.
    #[test]
    fn the_planar_pass_along_s_is_the_general_pass_to_rounding_and_its_objective_bit_for_bit() {
        use crate::control::ObstacleDistance;
        let (mut checked, mut largest, mut largest_gradient) = (0, 0.0_f64, 0.0_f64);
        for model in [paper_slave(), turned_planar_chain()] {
            let mut planar = PlanarPassAlongS::<3>::of(&model).unwrap();
            for (axes, distance, compensation) in [
                (vec![0, 1], ObstacleDistance::LinkEnd, false),
                (vec![0, 1], ObstacleDistance::ClosestPoint, true),
                (vec![1], ObstacleDistance::LinkEnd, true),
                (vec![0, 1, 2], ObstacleDistance::ClosestPoint, false),
            ] {
                let m = axes.len();
                let params = ControllerParams {
                    task_axes: axes,
                    kp: vec![1000.0, 800.0, 600.0][..m].to_vec(),
                    kd: vec![40.0, 30.0, 20.0][..m].to_vec(),
                    ki: vec![5.0, 3.0, 1.0][..m].to_vec(),
                    master_offset: vec![0.05, -0.1, 0.0][..m].to_vec(),
                    obstacle_distance: distance,
                    gravity_compensation: compensation,
                    ..ControllerParams::paper(3)
                };
                assert!(PlanarPassAlongS::<3>::applies(&params));
                let mut closed_loop = ClosedLoop::new(model.clone(), params.clone()).unwrap();
                for state in 0..5 {
                    let x = |j: usize, scale: f64| {
                        scale * ((0.9 * j as f64 + 1.3 * state as f64 + 0.2).sin())
                    };
                    let target = TaskTarget {
                        position: [x(20, 0.3), x(21, 0.3), x(22, 0.1)],
                        velocity: [x(23, 0.05), x(24, 0.05), x(25, 0.05)],
                    };
                    let q: Vec<f64> = (0..3).map(|j| x(j, 1.2)).collect();
                    let v: Vec<f64> = (0..3).map(|j| x(j + 3, 0.8)).collect();
                    let q_i: Vec<f64> = (0..m).map(|k| x(k + 6, 0.02)).collect();
                    let tau_o: Vec<f64> = (0..3).map(|j| x(j + 9, 0.1)).collect();
                    let point = OperatingPoint {
                        target: &target,
                        q: &q,
                        v: &v,
                        error_integral: &q_i,
                        tau_o: &tau_o,
                    };
                    let torque = closed_loop.evaluate_torque(&point);
                    let _ = closed_loop.dynamics(torque, &point).unwrap();
                    let s = DMatrix::from_fn(6 + m, 3, |i, j| 0.02 * x(i + 7 * j + 30, 1.0));
                    let all_obstacles = [
                        ObstacleObservation {
                            position: Vector3::new(x(40, 0.3), x(41, 0.3), 0.0),
                            radius: 0.02,
                            stamp: 0.0,
                        },
                        ObstacleObservation {
                            position: Vector3::new(x(42, 0.4), x(43, 0.4), x(44, 0.1)),
                            radius: 0.03,
                            stamp: 0.0,
                        },
                    ];
                    // Every other state without obstacles: then the distance is not read,
                    // and the pass takes its hand-written objective for either distance.
                    let obstacles: &[ObstacleObservation] =
                        if state % 2 == 0 { &all_obstacles } else { &[] };
                    let along = along_s(&closed_loop, &s, &point, obstacles);
                    let rates = || {
                        let mut rates = SensitivityRates::new(3, m);
                        rates.rate_v.fill(f64::NAN);
                        rates.gradient.fill(f64::NAN);
                        rates.objective = f64::NAN;
                        rates
                    };
                    let (mut general, mut fixed) = (rates(), rates());
                    along.run(&mut ResidualPass::<3>::new(along.model, m), &mut general);
                    planar.run(&along, &mut fixed);
                    assert!(general.rate_v.iter().all(|r| r.abs() > 1e-9));
                    assert!(general.gradient.iter().all(|g| g.abs() > 1e-12));
                    let case = format!("{}, {:?}, state {state}", model.name, params.task_axes);
                    let gradient = |r: &SensitivityRates| {
                        DMatrix::from_column_slice(r.gradient.len(), 1, r.gradient.as_slice())
                    };
                    let within = |fixed: &DMatrix<f64>, general: &DMatrix<f64>, what: &str| {
                        let (scale, difference) = (general.amax(), (fixed - general).amax());
                        assert!(
                            difference <= 1e-13 * scale,
                            "{what}, {case}: {fixed} against {general} (up to {scale})"
                        );
                        difference / scale
                    };
                    largest = largest.max(within(&fixed.rate_v, &general.rate_v, "Ṡ_v"));
                    let gradient_difference =
                        within(&gradient(&fixed), &gradient(&general), "∇I_a");
                    largest_gradient = largest_gradient.max(gradient_difference);
                    assert_eq!(
                        fixed.objective.to_bits(),
                        general.objective.to_bits(),
                        "{case}"
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 2 * 4 * 5);
        println!("largest |ΔṠ_v| / max |Ṡ_v|: {largest:e}");
        println!("largest |Δ∇I_a| / max |∇I_a|: {largest_gradient:e}");
    }

    /// The pass along S of the paper's slave with three directions (one pass of a compile-time
    /// width) gives what the passes of four and eight directions give (a width read at run time).
    #[test]
    fn the_one_pass_of_full_width_gives_the_wider_passes_numbers() {
        let mut closed_loop = ClosedLoop::new(paper_slave(), ControllerParams::paper(3)).unwrap();
        let target = TaskTarget {
            position: [0.2, -0.3, 0.0],
            velocity: [0.01, -0.02, 0.0],
        };
        let (q, v) = ([0.4, -0.9, 1.0], [0.7, -0.3, 0.2]);
        let point = OperatingPoint {
            target: &target,
            q: &q,
            v: &v,
            error_integral: &[0.01, -0.02],
            tau_o: &[0.05, -0.03, 0.02],
        };
        let torque = closed_loop.evaluate_torque(&point);
        let _ = closed_loop.dynamics(torque, &point).unwrap();
        let s = DMatrix::from_fn(8, 3, |i, j| 0.01 * (i as f64 - 2.5 * j as f64 + 0.3));
        let obstacles = [ObstacleObservation {
            position: Vector3::new(0.05, -0.2, 0.0),
            radius: 0.02,
            stamp: 0.0,
        }];
        let along = along_s(&closed_loop, &s, &point, &obstacles);
        let rates = || SensitivityRates::new(3, 2);
        let (mut three, mut four, mut eight) = (rates(), rates(), rates());
        along.run(&mut ResidualPass::<3>::new(along.model, 2), &mut three);
        along.run(&mut ResidualPass::<4>::new(along.model, 2), &mut four);
        along.run(&mut ResidualPass::<8>::new(along.model, 2), &mut eight);
        assert!(three.rate_v.amax() > 1e-3 && three.gradient.amax() > 1e-6);
        for (wide, k) in [(&four, 4), (&eight, 8)] {
            assert_eq!(three.rate_v, wide.rate_v, "Ṡ_v, {k} directions");
            assert_eq!(three.gradient, wide.gradient, "∇I_a, {k} directions");
            assert_eq!(three.objective, wide.objective, "I_a, {k} directions");
        }
    }
}
