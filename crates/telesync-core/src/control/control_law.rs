//! The control law of eq (4) and the types the closed loop and its derivative passes share.
//!
//! τ_c(q, q̇, q_I, τ_O) = Jᵀ F + τ_O − K_N N(q) q̇, F = K_P e + K_D ė + K_I q_I (N),
//!
//! with e = X_target − h(q) (m) and ė = Ẋ_target − J q̇ (m/s) on the m task axes, J the 3 × n
//! tool Jacobian's task rows, K_P, K_D, K_I diagonal, and the null-space damping of
//! [`super::null_space`] (zero at K_N = 0). [`control_torque`] computes it generic over the
//! scalar (f64, or the dual numbers of a derivative pass) from the kinematics in a
//! [`RobotData`]; [`task_torque`] is its Jᵀ F + τ_O, one body for every chain, with the number
//! of joints known when compiled up to [`crate::cholesky::FIXED_MAX`] (unrolled, no index checks) and
//! read at run time past it, the same operations in the same order either way.
//!
//! The closed loop is evaluated at an [`OperatingPoint`]; its linearization is a
//! [`Linearization`] (the blocks of A = ∂f/∂ξ and B = ∂f/∂τ_O), and one pass along the columns
//! of S gives [`SensitivityRates`]. [`DERIVATIVE_CHUNK`] and [`SENSITIVITY_CHUNK`] are the dual
//! widths of the passes.

use nalgebra::{DMatrix, DVector, Vector3};

use super::null_space::add_null_space_damping;
use super::params::ControllerParams;
use super::step::TaskTarget;
use crate::{Real, RobotData};

/// Number of derivative directions carried by one dual-number pass.
pub const DERIVATIVE_CHUNK: usize = 8;

/// Columns of S carried by one dual-number pass along S for chains of up to this many joints;
/// longer chains take `DERIVATIVE_CHUNK` (8) columns a pass (fewer, wider passes).
pub const SENSITIVITY_CHUNK: usize = 4;

/// Longest chain the stack buffers of a linearization hold.
pub(crate) const MAX_DOF: usize = 64;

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

impl SensitivityRates {
    pub(super) fn new(n: usize, m: usize) -> Self {
        Self {
            stiff: Linearization::new(n, m),
            rate_v: DMatrix::zeros(n, n),
            gradient: DVector::zeros(n),
            objective: 0.0,
        }
    }
}

/// The control torque τ_c = Jᵀ F + τ_O − K_N N q̇ at `point` into `tau` (n), from the tool
/// position and Jacobian at `point.q` in `data`.
#[inline]
pub(crate) fn control_torque<T: Real>(
    params: &ControllerParams,
    data: &RobotData<T>,
    point: &OperatingPoint<T>,
    tau: &mut [T],
) {
    let n = point.v.len();
    let (columns, _) = data.jacobian.as_slice()[..3 * n].as_chunks::<3>();
    let tool = &data.tool_position;
    crate::size::with_fixed_size!(n, task_torque::<T>(params, columns, tool, point, tau));
    add_null_space_damping(params, data, point.v, tau);
}

/// Jᵀ F + τ_O of [`control_torque`] into `tau` (n), from the columns of the 3 × n tool
/// Jacobian `columns` (m/rad or 1) and the tool position `tool` (m) at `point.q`, for n = N
/// joints known when compiled (N = 0: n = `point.v.len()`, read at run time). The task axes,
/// their gains and `point.error_integral` have m ≤ 3 entries (validated parameters); m is
/// dispatched here, so that the loops over the axes are unrolled.
#[inline(always)]
pub(crate) fn task_torque<const N: usize, T: Real>(
    params: &ControllerParams,
    columns: &[[T; 3]],
    tool: &Vector3<T>,
    point: &OperatingPoint<T>,
    tau: &mut [T],
) {
    match params.task_axes.len() {
        0 => task_torque_on_axes::<N, 0, T>(params, columns, tool, point, tau),
        1 => task_torque_on_axes::<N, 1, T>(params, columns, tool, point, tau),
        2 => task_torque_on_axes::<N, 2, T>(params, columns, tool, point, tau),
        _ => task_torque_on_axes::<N, 3, T>(params, columns, tool, point, tau),
    }
}

/// [`task_torque`] on the first M of `params.task_axes`.
#[inline(always)]
fn task_torque_on_axes<const N: usize, const M: usize, T: Real>(
    params: &ControllerParams,
    columns: &[[T; 3]],
    tool: &Vector3<T>,
    point: &OperatingPoint<T>,
    tau: &mut [T],
) {
    let n = if N == 0 { point.v.len() } else { N };
    let (columns, v, tau_o) = (&columns[..n], &point.v[..n], &point.tau_o[..n]);
    let tau = &mut tau[..n];
    let (target, target_velocity) = (&point.target.position, &point.target.velocity);
    let axes: [usize; M] = std::array::from_fn(|k| params.task_axes[k]);
    let (kp, kd, ki) = (&params.kp[..M], &params.kd[..M], &params.ki[..M]);
    let q_i = &point.error_integral[..M];
    // The force F on the task axes (N).
    let mut force = [T::zero(); M];
    for (k, &axis) in axes.iter().enumerate() {
        let e = T::cst(target[k]) - tool[axis];
        let mut tool_velocity = T::zero();
        for (column, &v_j) in columns.iter().zip(v) {
            tool_velocity += column[axis] * v_j;
        }
        let e_dot = T::cst(target_velocity[k]) - tool_velocity;
        force[k] = e * kp[k] + e_dot * kd[k] + q_i[k] * ki[k];
    }
    for ((t_j, column), &tau_o_j) in tau.iter_mut().zip(columns).zip(tau_o) {
        let mut t = tau_o_j;
        for (&axis, &f) in axes.iter().zip(&force) {
            t += column[axis] * f;
        }
        *t_j = t;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::null_space::add_null_space_gain;
    use crate::kinematics::{forward_kinematics, tool_jacobian};
    use crate::robots::{paper_slave, uniform_chain};

    /// The control torque is Jᵀ (K_P e + K_D ė + K_I q_I) + τ_O − K_N N q̇ written with
    /// matrices (N formed whole), to 1e-12 of its largest entry, and the same bits with the
    /// chain's size known when compiled as read at run time: chains of 1 to 9 joints (the fixed
    /// sizes and past them), one to three task axes, the null-space damping off and on, moving
    /// targets and non-zero q_I and τ_O.
    #[test]
    fn the_control_torque_is_the_task_force_through_the_jacobian_transpose_at_every_size() {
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
                let mut data = RobotData::<f64>::new(&model);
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
                    forward_kinematics(&model, &mut data, &q);
                    tool_jacobian(&model, &mut data);
                    let mut tau = vec![f64::NAN; n];
                    control_torque(&params, &data, &point, &mut tau);
                    // The same body with n read at run time.
                    let (columns, _) = data.jacobian.as_slice().as_chunks::<3>();
                    let mut run_time = vec![f64::NAN; n];
                    let tool = &data.tool_position;
                    task_torque::<0, f64>(&params, columns, tool, &point, &mut run_time);
                    add_null_space_damping(&params, &data, &v, &mut run_time);
                    assert_eq!(tau, run_time, "n = {n}, {:?}, q = {q:?}", params.task_axes);
                    // The reference, with matrices.
                    let axes = &params.task_axes;
                    let j = DMatrix::from_fn(m, n, |k, i| data.jacobian[(axes[k], i)]);
                    let v_vector = DVector::from_column_slice(&v);
                    let tool_velocity = &j * &v_vector;
                    let force = DVector::from_fn(m, |k, _| {
                        let e = target.position[k] - data.tool_position[axes[k]];
                        let e_dot = target.velocity[k] - tool_velocity[k];
                        params.kp[k] * e + params.kd[k] * e_dot + params.ki[k] * q_i[k]
                    });
                    let mut null_space = DMatrix::zeros(n, n);
                    add_null_space_gain(&params, &j, -1.0, &mut null_space);
                    let reference = j.transpose() * force
                        + DVector::from_column_slice(&tau_o)
                        + null_space * &v_vector;
                    let scale = reference.amax();
                    for (i, (t, r)) in tau.iter().zip(reference.iter()).enumerate() {
                        assert!(
                            (t - r).abs() <= 1e-12 * scale,
                            "τ_{i}, n = {n}, {:?}: {t} against {r}",
                            params.task_axes
                        );
                    }
                    pushed += tau.iter().any(|t| t.abs() > 1e-3) as usize;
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
