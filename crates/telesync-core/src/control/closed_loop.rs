//! The closed loop of eq (8) and its linearization.
//!
//! ξ = [q, q̇, q_I] (2n + m), ξ̇ = f(ξ, τ_O) = [q̇; M⁻¹(τ_c − N); X_target − h(q)] with the control
//! torque τ_c(q, q̇, q_I, τ_O) = Jᵀ(K_P e + K_D ė + K_I q_I) + τ_O − K_N N(q) q̇, e = X_target −
//! h(q) and ė = Ẋ_target − J q̇ (the target and its velocity are inputs, held during a
//! linearization). The last term, the joint damping in the task's null space of
//! [`super::null_space`] (N = I − J⁺ J), is not in the paper and is zero at its default K_N = 0;
//! where it is on it is part of τ_c everywhere below: in f, in the dual-number passes (which
//! differentiate N(q) through the lifted Jacobian) and in the stiff part of the
//! implicit–explicit step.
//!
//! The sensitivity equation needs A = ∂f/∂ξ and B = ∂f/∂τ_O. Their only non-trivial blocks are
//! ∂q̈/∂q and ∂q̈/∂q̇. These come without differentiating the Cholesky solve: q̈ is defined by the
//! residual r(q, q̇, q̈) = ID(q, q̇, q̈) − τ_c(q, q̇) = 0, with ID the Newton–Euler inverse dynamics,
//! so by the implicit-function theorem ∂q̈/∂x = −M⁻¹ ∂r/∂x at fixed q̈. One forward-mode pass of
//! the kinematics, τ_c and ID with dual numbers seeded along q and q̇ (2n directions, in chunks of
//! [`DERIVATIVE_CHUNK`]) gives ∂r/∂(q, q̇) exactly; the rest is analytic:
//! ∂q̈/∂q_I = M⁻¹ Jᵀ K_I, ∂q̈/∂τ_O = M⁻¹, ∂q̇_I/∂q = −J. The passes themselves are in
//! [`super::derivative_passes`].

use std::sync::Arc;

use nalgebra::{DMatrix, DVector, Vector3};

use super::derivative_passes::{AlongS, ResidualPass, SPass};
use super::stiff_part::stiff_part;
use super::{ControllerParams, TaskTarget};
use crate::cholesky;
use crate::dynamics::forward::{
    fixed_size_mass_matrix_and_bias, forward_dynamics_at_kinematics_with, MassMatrixAndBias,
};
use crate::dynamics::{forward_dynamics_at_kinematics, gravity_at_kinematics};
use crate::kinematics::{forward_kinematics, tool_jacobian};
use crate::scalar::{derivative, seeded, Dual};
use crate::{ModelError, Real, RobotData, RobotModel};

/// Number of derivative directions carried by one dual-number pass.
pub const DERIVATIVE_CHUNK: usize = 8;
type Chunk = Dual<DERIVATIVE_CHUNK>;

/// Longest chain the stack buffers of a linearization hold.
pub(crate) const MAX_DOF: usize = 64;

/// The blocks of A = ∂f/∂ξ and B = ∂f/∂τ_O at one state.
#[derive(Debug, Clone)]
pub struct Linearization {
    /// ∂q̈/∂q (n × n).
    pub dqdd_dq: DMatrix<f64>,
    /// ∂q̈/∂q̇ (n × n).
    pub dqdd_dv: DMatrix<f64>,
    /// ∂q̈/∂q_I = M⁻¹ Jᵀ K_I (n × m).
    pub dqdd_dqi: DMatrix<f64>,
    /// ∂q̈/∂τ_O = M⁻¹ (n × n).
    pub dqdd_dtau: DMatrix<f64>,
    /// Task Jacobian J (m × n): ∂q̇_I/∂q = −J.
    pub task_jacobian: DMatrix<f64>,
    /// q̈ of the closed loop at this state (n).
    pub qdd: DVector<f64>,
}

impl Linearization {
    pub(super) fn new(n: usize, m: usize) -> Self {
        Self {
            dqdd_dq: DMatrix::zeros(n, n),
            dqdd_dv: DMatrix::zeros(n, n),
            dqdd_dqi: DMatrix::zeros(n, m),
            dqdd_dtau: DMatrix::zeros(n, n),
            task_jacobian: DMatrix::zeros(m, n),
            qdd: DVector::zeros(n),
        }
    }

    /// The full A (2n + m square), for tests and analysis (allocates).
    pub fn state_matrix(&self) -> DMatrix<f64> {
        let (n, m) = (self.qdd.len(), self.task_jacobian.nrows());
        let mut a = DMatrix::zeros(2 * n + m, 2 * n + m);
        a.view_mut((0, n), (n, n)).fill_with_identity();
        a.view_mut((n, 0), (n, n)).copy_from(&self.dqdd_dq);
        a.view_mut((n, n), (n, n)).copy_from(&self.dqdd_dv);
        a.view_mut((n, 2 * n), (n, m)).copy_from(&self.dqdd_dqi);
        a.view_mut((2 * n, 0), (m, n))
            .copy_from(&(-&self.task_jacobian));
        a
    }
}

/// Columns of S carried by one dual-number pass along S for chains of up to this many joints;
/// longer chains take `DERIVATIVE_CHUNK` (8) columns a pass (fewer, wider passes).
pub const SENSITIVITY_CHUNK: usize = 4;

/// What one dual-number pass along the columns of S gives (for the implicit–explicit step).
#[derive(Debug, Clone)]
pub struct SensitivityRates {
    /// The stiff part L of A, in the blocks of a [`Linearization`]:
    /// dqdd_dq = −M⁻¹ Jᵀ K_P J, dqdd_dv = −M⁻¹ (Jᵀ K_D J + B + K_N N), dqdd_dqi = M⁻¹ Jᵀ K_I,
    /// task_jacobian = J, qdd = q̈ (dqdd_dtau is not filled).
    pub stiff: Linearization,
    /// Velocity rows of Ṡ = A S + B at the current S (n × n): column j is the derivative of q̈
    /// along (S_j, e_j).
    pub rate_v: DMatrix<f64>,
    /// ∇_τO I_a = (∂I_a/∂ξ) S (n).
    pub gradient: DVector<f64>,
    /// I_a.
    pub objective: f64,
}

/// The closed loop's operating point: the slave's target (held over a linearization) and the
/// state ξ = [q, q̇, q_I] with the optimal term τ_O at which the closed loop is evaluated.
/// `T` is `f64`, or the dual numbers of a derivative pass.
#[derive(Debug, Clone, Copy)]
pub struct OperatingPoint<'a, T = f64> {
    /// The slave's target on the task axes (position m, velocity m/s).
    pub target: &'a TaskTarget,
    /// Joint positions q (n, rad or m).
    pub q: &'a [T],
    /// Joint velocities q̇ (n, rad/s or m/s).
    pub v: &'a [T],
    /// The PID's error integral q_I (m, m·s).
    pub error_integral: &'a [T],
    /// The optimal term τ_O (n, N·m or N).
    pub tau_o: &'a [T],
}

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
    /// general recursions otherwise): the same bits.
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

/// The control torque τ_c = Jᵀ F + τ_O − K_N N q̇ at `point` into `tau` (n), from the kinematics
/// and Jacobian at `point.q` in `data`.
pub(crate) fn control_torque<T: Real>(
    params: &ControllerParams,
    data: &RobotData<T>,
    point: &OperatingPoint<T>,
    tau: &mut [T],
) {
    let (v, q_i, tau_o) = (point.v, point.error_integral, point.tau_o);
    let (target, target_velocity) = (&point.target.position, &point.target.velocity);
    let n = v.len();
    // The 3 × n tool Jacobian's columns, on its column-major storage.
    let columns = || data.jacobian.as_slice()[..3 * n].chunks_exact(3);
    let mut force = [T::zero(); 3];
    for (k, &axis) in params.task_axes.iter().enumerate() {
        let e = T::cst(target[k]) - data.tool_position[axis];
        let mut tool_velocity = T::zero();
        for (column, &v_j) in columns().zip(v) {
            tool_velocity += column[axis] * v_j;
        }
        let e_dot = T::cst(target_velocity[k]) - tool_velocity;
        force[k] = e * params.kp[k] + e_dot * params.kd[k] + q_i[k] * params.ki[k];
    }
    for ((t_j, column), &tau_o_j) in tau[..n].iter_mut().zip(columns()).zip(&tau_o[..n]) {
        let mut t = tau_o_j;
        for (k, &axis) in params.task_axes.iter().enumerate() {
            t += column[axis] * force[k];
        }
        *t_j = t;
    }
    super::null_space::add_null_space_damping(params, data, v, tau);
}

/// [`control_torque`] in f64, with n = N known when compiled for chains of up to
/// [`cholesky::FIXED_MAX`] joints and the number of task axes m (N = 0: the generic loops): the
/// same operations in the same order, so the same bits, with the task rows of J gathered once
/// and no index checks.
fn control_torque_f64(
    params: &ControllerParams,
    data: &RobotData<f64>,
    point: &OperatingPoint,
    tau: &mut [f64],
) {
    cholesky::with_fixed_size!(
        point.v.len(),
        control_torque_fixed(params, data, point, tau)
    )
}

/// [`control_torque_f64`] for N joints (N = 0: [`control_torque`] itself), with the number of
/// task axes m (1 to 3, as validated) also known when compiled.
#[inline(always)]
fn control_torque_fixed<const N: usize>(
    params: &ControllerParams,
    data: &RobotData<f64>,
    point: &OperatingPoint,
    tau: &mut [f64],
) {
    if N == 0 {
        return control_torque(params, data, point, tau);
    }
    let (columns, _) = data.jacobian.as_slice()[..3 * N].as_chunks::<3>();
    let columns: &[[f64; 3]; N] = columns.try_into().expect("N joints");
    let task_tau: &mut [f64; N] = (&mut tau[..N]).try_into().expect("N joints");
    task_torque_fixed(params, columns, &data.tool_position, point, task_tau);
    super::null_space::add_null_space_damping(params, data, point.v, tau);
}

/// Jᵀ F + τ_O of [`control_torque`] (the null-space damping left to the caller) for N joints
/// known when compiled, from the columns of the 3 × N tool Jacobian `columns` and the tool
/// position `tool` at `point.q`, into `tau`: the same operations in the same order, so the same
/// bits, without index checks in the loops.
#[inline(always)]
pub(crate) fn task_torque_fixed<T: Real, const N: usize>(
    params: &ControllerParams,
    columns: &[[T; 3]; N],
    tool: &Vector3<T>,
    point: &OperatingPoint<T>,
    tau: &mut [T; N],
) {
    match params.task_axes.len() {
        0 => task_torque_on_axes::<T, N, 0>(params, columns, tool, point, tau),
        1 => task_torque_on_axes::<T, N, 1>(params, columns, tool, point, tau),
        2 => task_torque_on_axes::<T, N, 2>(params, columns, tool, point, tau),
        _ => task_torque_on_axes::<T, N, 3>(params, columns, tool, point, tau),
    }
}

/// [`task_torque_fixed`] on M task axes known when compiled (the first M of
/// `params.task_axes`, with as many gains and `point.error_integral` entries: validated
/// parameters have them).
#[inline(always)]
fn task_torque_on_axes<T: Real, const N: usize, const M: usize>(
    params: &ControllerParams,
    columns: &[[T; 3]; N],
    tool: &Vector3<T>,
    point: &OperatingPoint<T>,
    tau: &mut [T; N],
) {
    let (v, tau_o): (&[T; N], &[T; N]) = (
        point.v[..N].try_into().expect("N joints"),
        point.tau_o[..N].try_into().expect("N joints"),
    );
    let (target, target_velocity) = (&point.target.position, &point.target.velocity);
    let (kp, kd, ki) = (&params.kp[..M], &params.kd[..M], &params.ki[..M]);
    let q_i = &point.error_integral[..M];
    // The task axes and the force F on them.
    let axes: [usize; M] = std::array::from_fn(|k| params.task_axes[k]);
    let mut force = [T::zero(); M];
    for k in 0..M {
        let axis = axes[k];
        let e = T::cst(target[k]) - tool[axis];
        let mut tool_velocity = T::zero();
        for j in 0..N {
            tool_velocity += columns[j][axis] * v[j];
        }
        let e_dot = T::cst(target_velocity[k]) - tool_velocity;
        force[k] = e * kp[k] + e_dot * kd[k] + q_i[k] * ki[k];
    }
    for j in 0..N {
        let mut t = tau_o[j];
        for k in 0..M {
            t += columns[j][axes[k]] * force[k];
        }
        tau[j] = t;
    }
}

/// [`task_torque_fixed`] on dual numbers of K directions with the tangents written out by
/// hand: the primal τ_c = Jᵀ F + τ_O (N, N·m or N) in f64 by the dual value parts' operations
/// in the same order (the same bits), then its tangent along each direction d,
///
/// δτ_c = δJᵀ F + Jᵀ δF + δτ_O,  δF_k = kp_k δe_k + kd_k δė_k + ki_k δq_I,k (N),
///
/// with δe_k = −δp_tool[a_k] (m), δė_k = −(δJ q̇ + J δq̇)[a_k] (m/s) on the task axes a_k, read
/// from the inputs' `eps`: `columns` (the 3 × N tool Jacobian's columns, m/rad), `tool` (the
/// tool position, m), `point.v` (q̇, n), `point.error_integral` (q_I, m) and `point.tau_o`
/// (τ_O, n). The same numbers as [`task_torque_fixed`]'s derivative parts in exact
/// arithmetic, to rounding in f64.
#[inline(always)]
pub(crate) fn task_torque_tangents<const N: usize, const K: usize>(
    params: &ControllerParams,
    columns: &[[Dual<K>; 3]; N],
    tool: &Vector3<Dual<K>>,
    point: &OperatingPoint<Dual<K>>,
    tau: &mut [Dual<K>; N],
) {
    match params.task_axes.len() {
        0 => task_torque_tangents_on_axes::<N, K, 0>(params, columns, tool, point, tau),
        1 => task_torque_tangents_on_axes::<N, K, 1>(params, columns, tool, point, tau),
        2 => task_torque_tangents_on_axes::<N, K, 2>(params, columns, tool, point, tau),
        _ => task_torque_tangents_on_axes::<N, K, 3>(params, columns, tool, point, tau),
    }
}

/// [`task_torque_tangents`] on M task axes known when compiled (as [`task_torque_on_axes`]).
#[inline(always)]
fn task_torque_tangents_on_axes<const N: usize, const K: usize, const M: usize>(
    params: &ControllerParams,
    columns: &[[Dual<K>; 3]; N],
    tool: &Vector3<Dual<K>>,
    point: &OperatingPoint<Dual<K>>,
    tau: &mut [Dual<K>; N],
) {
    let (v, tau_o): (&[Dual<K>; N], &[Dual<K>; N]) = (
        point.v[..N].try_into().expect("N joints"),
        point.tau_o[..N].try_into().expect("N joints"),
    );
    let (target, target_velocity) = (&point.target.position, &point.target.velocity);
    let (kp, kd, ki) = (&params.kp[..M], &params.kd[..M], &params.ki[..M]);
    let q_i = &point.error_integral[..M];
    let axes: [usize; M] = std::array::from_fn(|k| params.task_axes[k]);
    let mut force = [0.0; M];
    let mut force_tangent = [[0.0; K]; M];
    for k in 0..M {
        let axis = axes[k];
        // e = X_k − p_tool[a] (m), ė = Ẋ_k − (J q̇)[a] (m/s): the primal as the dual value
        // parts run it (the sum from zero, in joint order).
        let e = target[k] - tool[axis].re;
        let mut tool_velocity = 0.0;
        for j in 0..N {
            tool_velocity += columns[j][axis].re * v[j].re;
        }
        let e_dot = target_velocity[k] - tool_velocity;
        force[k] = e * kp[k] + e_dot * kd[k] + q_i[k].re * ki[k];
        // δF = −kp δp_tool[a] − kd Σ_j (δJ_aj q̇_j + J_aj δq̇_j) + ki δq_I (N).
        for d in 0..K {
            let mut velocity_tangent = 0.0;
            for j in 0..N {
                let jacobian = &columns[j][axis];
                velocity_tangent += jacobian.eps[d] * v[j].re + jacobian.re * v[j].eps[d];
            }
            force_tangent[k][d] =
                q_i[k].eps[d] * ki[k] - tool[axis].eps[d] * kp[k] - velocity_tangent * kd[k];
        }
    }
    for j in 0..N {
        // τ_j = τ_O,j + Σ_k J_{a_k j} F_k; δτ_j = δτ_O,j + Σ_k (δJ_{a_k j} F_k + J_{a_k j} δF_k).
        let mut t = tau_o[j];
        for k in 0..M {
            let jacobian = &columns[j][axes[k]];
            t.re += jacobian.re * force[k];
            for d in 0..K {
                t.eps[d] += jacobian.eps[d] * force[k] + jacobian.re * force_tangent[k][d];
            }
        }
        tau[j] = t;
    }
}

impl ClosedLoop {
    /// Builds the closed loop of `model` under `params` (validated).
    pub fn new(model: RobotModel, params: ControllerParams) -> Result<Self, super::ParamError> {
        let n = model.dof();
        params.validate(n)?;
        if n > MAX_DOF {
            return Err(super::ParamError {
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
            rates: SensitivityRates {
                stiff: Linearization::new(n, m),
                rate_v: DMatrix::zeros(n, n),
                gradient: DVector::zeros(n),
                objective: 0.0,
            },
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

    /// Kinematics, Jacobian and control torque at `point` into `self.torque`.
    pub fn evaluate_torque(&mut self, point: &OperatingPoint) {
        self.kinematics(point.q);
        self.torque_at_kinematics(point);
    }

    /// Forward kinematics and the tool Jacobian at q, into [`ClosedLoop::data`].
    pub fn kinematics(&mut self, q: &[f64]) {
        forward_kinematics(&self.model, &mut self.data, q);
        tool_jacobian(&self.model, &mut self.data);
    }

    /// The control torque at `point` into `self.torque`, at the kinematics of the last
    /// [`ClosedLoop::kinematics`] call (which must have been made at `point.q`).
    pub fn torque_at_kinematics(&mut self, point: &OperatingPoint) {
        control_torque_f64(&self.params, &self.data, point, self.torque.as_mut_slice());
        if self.params.gravity_compensation {
            gravity_at_kinematics(&self.model, &mut self.data);
            self.torque += &self.data.tau;
        }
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
        self.evaluate_torque(&OperatingPoint {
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

    /// A and B at `point` (see the module documentation). Allocation-free.
    pub fn linearize(&mut self, point: &OperatingPoint) -> Result<&Linearization, ModelError> {
        self.evaluate_torque(point);
        self.linearize_at_torque(point)
    }

    /// [`ClosedLoop::linearize`] when the kinematics and the torque have just been evaluated at
    /// the same point (as a controller step has), which it then does not repeat.
    pub fn linearize_at_torque(
        &mut self,
        point: &OperatingPoint,
    ) -> Result<&Linearization, ModelError> {
        self.dynamics_at_torque(point.q, point.v)?;
        Ok(self.linearize_at_dynamics(point))
    }

    /// The f64 closed loop at the kinematics and torque of the last [`ClosedLoop::kinematics`]
    /// and [`ClosedLoop::torque_at_kinematics`] calls: M, its Cholesky factor, the bias
    /// N = C q̇ + B q̇ + G and q̈ = M⁻¹ (τ_c − N), into [`ClosedLoop::data`].
    pub(crate) fn dynamics_at_torque(&mut self, q: &[f64], v: &[f64]) -> Result<(), ModelError> {
        let tau = self.torque.as_slice();
        match &self.measured_dynamics {
            Some(kernel) => {
                forward_dynamics_at_kinematics_with(kernel.as_ref(), &mut self.data, v, tau)
            }
            None => forward_dynamics_at_kinematics(&self.model, &mut self.data, q, v, tau),
        }
    }

    /// [`ClosedLoop::linearize_at_torque`] after [`ClosedLoop::dynamics_at_torque`] at the same
    /// point, which it then does not repeat.
    pub(crate) fn linearize_at_dynamics(&mut self, point: &OperatingPoint) -> &Linearization {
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

    /// The stiff part of A, the velocity rows of Ṡ = A S + B, and ∇_τO I_a at `point`, after
    /// [`ClosedLoop::kinematics`] and [`ClosedLoop::torque_at_kinematics`] at the same point, for
    /// the sensitivities `s` ((2n + m) × n) and the obstacles `obstacles`.
    ///
    /// One dual-number pass (per [`SENSITIVITY_CHUNK`] or `DERIVATIVE_CHUNK` (8) columns) seeded with ξ along the columns
    /// of S and τ_O along the unit directions differentiates the inverse-dynamics residual
    /// r = ID(q, q̇, q̈) − τ_c and the objective together: the derivative of q̈ along (S_j, e_j)
    /// is −M⁻¹ ∂r·(S_j, e_j), and I_a's derivative part is ∇_τO I_a. The stiff part is analytic.
    pub fn sensitivity_rates_at_torque(
        &mut self,
        point: &OperatingPoint,
        s: &DMatrix<f64>,
        obstacles: &[super::ObstacleObservation],
    ) -> Result<&SensitivityRates, ModelError> {
        self.dynamics_at_torque(point.q, point.v)?;
        Ok(self.sensitivity_rates_at_dynamics(point, s, obstacles))
    }

    /// [`ClosedLoop::sensitivity_rates_at_torque`] after [`ClosedLoop::dynamics_at_torque`] at
    /// the same point, which it then does not repeat.
    pub(crate) fn sensitivity_rates_at_dynamics(
        &mut self,
        point: &OperatingPoint,
        s: &DMatrix<f64>,
        obstacles: &[super::ObstacleObservation],
    ) -> &SensitivityRates {
        let rates = &mut self.rates;
        let stiff = &mut rates.stiff;
        stiff.qdd.copy_from(&self.data.qdd);
        copy_task_jacobian(&self.params, &self.data, &mut stiff.task_jacobian);
        stiff_part(&self.model, &self.params, &self.data.mass_cholesky, stiff);
        // The pass along S, with the dual width that needs the fewest passes for this chain.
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robots::{paper_slave, uniform_chain};

    /// The hand-derived task torque tangents are the dual task torque's derivative parts, to
    /// 1e-13 of each joint's largest, with the primal bit for bit: 2000 random Jacobians (their
    /// z rows too), tool positions, q̇, q_I and τ_O with random tangents along three
    /// directions, random gains and targets, 0 to 3 task axes.
    #[test]
    fn the_hand_derived_task_torque_tangents_are_the_dual_task_torque() {
        use crate::control::objective::tests::Random;
        let mut random = Random(0x2545_f491_4f6c_dd1d);
        let axes = [
            vec![],
            vec![0],
            vec![1],
            vec![2],
            vec![0, 1],
            vec![1, 0],
            vec![0, 2],
            vec![0, 1, 2],
        ];
        let mut largest = 0.0_f64;
        let dual_number = |random: &mut Random, scale: f64| {
            seeded(
                random.uniform(-scale, scale),
                std::array::from_fn(|_| random.uniform(-scale, scale)),
            )
        };
        for case in 0..2000 {
            let mut params = ControllerParams::paper(3);
            params.task_axes = axes[random.below(axes.len())].clone();
            let m = params.task_axes.len();
            params.kp = (0..m).map(|_| random.uniform(10.0, 2000.0)).collect();
            params.kd = (0..m).map(|_| random.uniform(1.0, 100.0)).collect();
            params.ki = (0..m).map(|_| random.uniform(0.0, 10.0)).collect();
            let columns: [[Dual<3>; 3]; 3] =
                std::array::from_fn(|_| std::array::from_fn(|_| dual_number(&mut random, 0.5)));
            let tool = Vector3::from_fn(|_, _| dual_number(&mut random, 0.5));
            let q: Vec<Dual<3>> = (0..3).map(|_| dual_number(&mut random, 2.0)).collect();
            let v: Vec<Dual<3>> = (0..3).map(|_| dual_number(&mut random, 1.0)).collect();
            let q_i: Vec<Dual<3>> = (0..m).map(|_| dual_number(&mut random, 0.05)).collect();
            let tau_o: Vec<Dual<3>> = (0..3).map(|_| dual_number(&mut random, 0.2)).collect();
            let target = TaskTarget {
                position: std::array::from_fn(|_| random.uniform(-0.5, 0.5)),
                velocity: std::array::from_fn(|_| random.uniform(-0.1, 0.1)),
            };
            let point = OperatingPoint {
                target: &target,
                q: &q,
                v: &v,
                error_integral: &q_i,
                tau_o: &tau_o,
            };
            let (mut dual, mut hand) = ([Dual::constant(f64::NAN); 3], [Dual::constant(0.0); 3]);
            task_torque_fixed(&params, &columns, &tool, &point, &mut dual);
            task_torque_tangents(&params, &columns, &tool, &point, &mut hand);
            for (j, (h, d)) in hand.iter().zip(&dual).enumerate() {
                assert_eq!(h.re.to_bits(), d.re.to_bits(), "τ_{j}, case {case}");
                let scale = d.eps.iter().fold(0.0_f64, |s, e| s.max(e.abs()));
                assert!(scale > 0.0, "τ_{j}, case {case}");
                for k in 0..3 {
                    let difference = (h.eps[k] - d.eps[k]).abs();
                    assert!(
                        difference <= 1e-13 * scale,
                        "δτ_{j} along {k}, case {case}: {} against {}",
                        h.eps[k],
                        d.eps[k]
                    );
                    largest = largest.max(difference / scale);
                }
            }
        }
        println!("largest |Δδτ_c| / max |δτ_c|: {largest:e}");
    }

    /// The f64 control torque with the chain's size known when compiled is the generic one, bit
    /// for bit: chains of 1 to 9 joints (the fixed sizes and past them), one to three task
    /// axes, the null-space damping off and on, moving targets and non-zero q_I and τ_O.
    #[test]
    fn the_fixed_size_control_torque_is_the_generic_one_bit_for_bit() {
        let mut models = vec![paper_slave()];
        models.extend((1..=9).map(uniform_chain));
        let (mut checked, mut pushed) = (0, 0);
        for model in models {
            let n = model.dof();
            for (axes, damping) in [(vec![0, 1], 0.0), (vec![1], 0.0), (vec![0, 1, 2], 0.4)] {
                let m = axes.len();
                if m > n {
                    continue;
                }
                let params = ControllerParams {
                    task_axes: axes,
                    kp: vec![1000.0, 800.0, 600.0][..m].to_vec(),
                    kd: vec![40.0, 30.0, 20.0][..m].to_vec(),
                    ki: vec![5.0, 3.0, 1.0][..m].to_vec(),
                    null_space_damping: damping,
                    master_offset: vec![0.05, -0.1, 0.0][..m].to_vec(),
                    ..ControllerParams::paper(n)
                };
                let mut closed_loop = ClosedLoop::new(model.clone(), params.clone()).unwrap();
                for k in 0..20 {
                    let phase = 0.41 * k as f64;
                    let q: Vec<f64> = (0..n).map(|i| 2.0 * (phase + i as f64).sin()).collect();
                    let v: Vec<f64> = (0..n)
                        .map(|i| 3.0 * (phase - 2.0 * i as f64).cos())
                        .collect();
                    let tau_o: Vec<f64> = (0..n).map(|i| (0.3 * phase + i as f64).sin()).collect();
                    let q_i = [0.01 * phase, -0.02, 0.003 * k as f64];
                    let target = TaskTarget {
                        position: [0.2 * phase.cos(), -0.3, 0.05],
                        velocity: [0.1, -0.2 * phase.sin(), 0.3],
                    };
                    let point = OperatingPoint {
                        target: &target,
                        q: &q,
                        v: &v,
                        error_integral: &q_i[..m],
                        tau_o: &tau_o,
                    };
                    closed_loop.kinematics(&q);
                    let (mut generic, mut fixed) = (vec![f64::NAN; n], vec![f64::NAN; n]);
                    control_torque(&params, closed_loop.data(), &point, &mut generic);
                    control_torque_f64(&params, closed_loop.data(), &point, &mut fixed);
                    assert_eq!(fixed, generic, "n = {n}, {:?}, q = {q:?}", params.task_axes);
                    assert!(generic.iter().all(|t| t.is_finite()));
                    pushed += generic.iter().any(|t| t.abs() > 1e-3) as usize;
                    checked += 1;
                }
            }
        }
        // Every chain with every axis set it has joints for (one joint: one axis).
        assert_eq!(checked, (10 * 3 - 2 - 1) * 20);
        assert!(
            pushed + 5 >= checked,
            "{pushed} of {checked} torques not zero"
        );
    }
}
