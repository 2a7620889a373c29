//! The closed loop of eq (8) and its linearization.
//!
//! ξ = [q, q̇, q_I] (2n + m), ξ̇ = f(ξ, τ_O) = [q̇; M⁻¹(τ_c − N); X_target − h(q)] with the control
//! torque τ_c(q, q̇, q_I, τ_O) = Jᵀ(K_P e + K_D ė + K_I q_I) + τ_O, e = X_target − h(q) and
//! ė = Ẋ_target − J q̇ (the target and its velocity are inputs, held during a linearization).
//!
//! The sensitivity equation needs A = ∂f/∂ξ and B = ∂f/∂τ_O. Their only non-trivial blocks are
//! ∂q̈/∂q and ∂q̈/∂q̇. These come without differentiating the Cholesky solve: q̈ is defined by the
//! residual r(q, q̇, q̈) = ID(q, q̇, q̈) − τ_c(q, q̇) = 0, with ID the Newton–Euler inverse dynamics,
//! so by the implicit-function theorem ∂q̈/∂x = −M⁻¹ ∂r/∂x at fixed q̈. One forward-mode pass of
//! the kinematics, τ_c and ID with dual numbers seeded along q and q̇ (2n directions, in chunks of
//! [`DERIVATIVE_CHUNK`]) gives ∂r/∂(q, q̇) exactly; the rest is analytic:
//! ∂q̈/∂q_I = M⁻¹ Jᵀ K_I, ∂q̈/∂τ_O = M⁻¹, ∂q̇_I/∂q = −J.

use nalgebra::{DMatrix, DVector};

use super::ControllerParams;
use crate::cholesky;
use crate::dynamics::{forward_dynamics_at_kinematics, gravity_at_kinematics, rnea};
use crate::kinematics::{forward_kinematics, lift_kinematics, tool_jacobian, Lift};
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
    fn new(n: usize, m: usize) -> Self {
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

/// The closed-loop model with its preallocated buffers.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    model: RobotModel,
    params: ControllerParams,
    data: RobotData<f64>,
    dual: RobotData<Chunk>,
    /// Control torque τ_c of the last evaluation (n).
    pub torque: DVector<f64>,
    residual_jacobian: DMatrix<f64>,
    linearization: Linearization,
    /// Dual-number inputs of a linearization pass (n each; q_i: m).
    dual_q: Vec<Chunk>,
    dual_v: Vec<Chunk>,
    dual_qdd: Vec<Chunk>,
    dual_q_i: Vec<Chunk>,
    dual_tau_o: Vec<Chunk>,
    dual_tau_c: Vec<Chunk>,
}

/// The control torque τ_c = Jᵀ F + τ_O into `tau` (n), from kinematics and Jacobian in `data`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn control_torque<T: Real>(
    params: &ControllerParams,
    data: &RobotData<T>,
    target: &[f64; 3],
    target_velocity: &[f64; 3],
    v: &[T],
    q_i: &[T],
    tau_o: &[T],
    tau: &mut [T],
) {
    let n = v.len();
    let mut force = [T::zero(); 3];
    for (k, &axis) in params.task_axes.iter().enumerate() {
        let e = T::cst(target[k]) - data.tool_position[axis];
        let mut tool_velocity = T::zero();
        for j in 0..n {
            tool_velocity += data.jacobian[(axis, j)] * v[j];
        }
        let e_dot = T::cst(target_velocity[k]) - tool_velocity;
        force[k] = e * params.kp[k] + e_dot * params.kd[k] + q_i[k] * params.ki[k];
    }
    for j in 0..n {
        let mut t = tau_o[j];
        for (k, &axis) in params.task_axes.iter().enumerate() {
            t += data.jacobian[(axis, j)] * force[k];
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
            dual: RobotData::new(&model),
            torque: DVector::zeros(n),
            residual_jacobian: DMatrix::zeros(n, 2 * n),
            linearization: Linearization::new(n, m),
            dual_q: vec![Chunk::constant(0.0); n],
            dual_v: vec![Chunk::constant(0.0); n],
            dual_qdd: vec![Chunk::constant(0.0); n],
            dual_q_i: vec![Chunk::constant(0.0); m],
            dual_tau_o: vec![Chunk::constant(0.0); n],
            dual_tau_c: vec![Chunk::constant(0.0); n],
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

    /// Kinematics, Jacobian and control torque at (q, q̇, q_I, τ_O) into `self.torque`.
    pub fn evaluate_torque(
        &mut self,
        target: &[f64; 3],
        target_velocity: &[f64; 3],
        q: &[f64],
        v: &[f64],
        q_i: &[f64],
        tau_o: &[f64],
    ) {
        self.kinematics(q);
        self.torque_at_kinematics(target, target_velocity, v, q_i, tau_o);
    }

    /// Forward kinematics and the tool Jacobian at q, into [`ClosedLoop::data`].
    pub fn kinematics(&mut self, q: &[f64]) {
        forward_kinematics(&self.model, &mut self.data, q);
        tool_jacobian(&self.model, &mut self.data);
    }

    /// The control torque into `self.torque`, at the kinematics of the last
    /// [`ClosedLoop::kinematics`] call.
    pub fn torque_at_kinematics(
        &mut self,
        target: &[f64; 3],
        target_velocity: &[f64; 3],
        v: &[f64],
        q_i: &[f64],
        tau_o: &[f64],
    ) {
        control_torque(
            &self.params,
            &self.data,
            target,
            target_velocity,
            v,
            q_i,
            tau_o,
            self.torque.as_mut_slice(),
        );
        if self.params.gravity_compensation {
            gravity_at_kinematics(&self.model, &mut self.data);
            self.torque += &self.data.tau;
        }
    }

    /// ξ̇ = f(ξ, τ_O) into `xi_dot` (2n + m), ξ = [q, q̇, q_I].
    pub fn rate(
        &mut self,
        target: &[f64; 3],
        target_velocity: &[f64; 3],
        xi: &[f64],
        tau_o: &[f64],
        xi_dot: &mut [f64],
    ) -> Result<(), ModelError> {
        let n = self.model.dof();
        let (q, rest) = xi.split_at(n);
        let (v, q_i) = rest.split_at(n);
        self.evaluate_torque(target, target_velocity, q, v, q_i, tau_o);
        forward_dynamics_at_kinematics(&self.model, &mut self.data, q, v, self.torque.as_slice())?;
        xi_dot[..n].copy_from_slice(v);
        xi_dot[n..2 * n].copy_from_slice(self.data.qdd.as_slice());
        for (k, &axis) in self.params.task_axes.iter().enumerate() {
            xi_dot[2 * n + k] = target[k] - self.data.tool_position[axis];
        }
        Ok(())
    }

    /// A and B at (ξ, τ_O) (see the module documentation). Allocation-free.
    pub fn linearize(
        &mut self,
        target: &[f64; 3],
        target_velocity: &[f64; 3],
        q: &[f64],
        v: &[f64],
        q_i: &[f64],
        tau_o: &[f64],
    ) -> Result<&Linearization, ModelError> {
        self.evaluate_torque(target, target_velocity, q, v, q_i, tau_o);
        self.linearize_at_torque(target, target_velocity, q, v, q_i, tau_o)
    }

    /// [`ClosedLoop::linearize`] when the kinematics and the torque have just been evaluated at
    /// the same arguments (as a controller step has), which it then does not repeat.
    pub fn linearize_at_torque(
        &mut self,
        target: &[f64; 3],
        target_velocity: &[f64; 3],
        q: &[f64],
        v: &[f64],
        q_i: &[f64],
        tau_o: &[f64],
    ) -> Result<&Linearization, ModelError> {
        let n = self.model.dof();
        let m = self.params.task_dim();
        // The f64 closed loop: M, its Cholesky factor and q̈ under τ_c.
        forward_dynamics_at_kinematics(&self.model, &mut self.data, q, v, self.torque.as_slice())?;
        let lin = &mut self.linearization;
        lin.qdd.copy_from(&self.data.qdd);
        for (k, &axis) in self.params.task_axes.iter().enumerate() {
            for j in 0..n {
                lin.task_jacobian[(k, j)] = self.data.jacobian[(axis, j)];
            }
        }
        // ∂r/∂(q, q̇) by dual numbers, DERIVATIVE_CHUNK directions per pass.
        for k in 0..m {
            self.dual_q_i[k] = Chunk::constant(q_i[k]);
        }
        for j in 0..n {
            self.dual_qdd[j] = Chunk::constant(lin.qdd[j]);
            self.dual_tau_o[j] = Chunk::constant(tau_o[j]);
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
                self.dual_q[j] = seeded(q[j], eq);
                self.dual_v[j] = seeded(v[j], ev);
            }
            // Kinematics and their exact tangents along the seeded q directions.
            lift_kinematics(
                &self.model,
                &self.data,
                |k, i| if start + k == i { 1.0 } else { 0.0 },
                Lift::Jacobian,
                &mut self.dual,
            );
            tool_jacobian(&self.model, &mut self.dual);
            control_torque(
                &self.params,
                &self.dual,
                target,
                target_velocity,
                &self.dual_v,
                &self.dual_q_i,
                &self.dual_tau_o,
                &mut self.dual_tau_c,
            );
            // With gravity compensation G(q) is in both ID and τ_c: it cancels from r.
            let gravity = !self.params.gravity_compensation;
            rnea(
                &self.model,
                &mut self.dual,
                &self.dual_q,
                &self.dual_v,
                &self.dual_qdd,
                gravity,
            );
            for i in 0..n {
                let r = self.dual.tau[i] - self.dual_tau_c[i];
                for d in 0..DERIVATIVE_CHUNK.min(2 * n - start) {
                    self.residual_jacobian[(i, start + d)] = -derivative(&r, d);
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
        Ok(&self.linearization)
    }
}
