//! The controller object: parameters, state and workspaces, and its allocation-free step.

use nalgebra::DVector;
use thiserror::Error;

use super::objective::objective_terms;
use super::{
    segment_distance, ClosedLoop, ControllerParams, MasterMap, ObstacleObservation, ParamError,
    SensitivityIntegrator, SensitivityScheme, VelocityEstimator, DERIVATIVE_CHUNK,
};
use crate::kinematics::{lift_kinematics, Lift};
use crate::scalar::{derivative, seeded, Dual};
use crate::{Kinematics, ModelError, RobotData, RobotModel};

/// Everything one control tick reads.
#[derive(Debug, Clone, Copy)]
pub struct StepInput<'a> {
    /// Time of the readings (s).
    pub time: f64,
    /// Slave joint positions (n, rad or m).
    pub q: &'a [f64],
    /// Slave joint velocities (n).
    pub v: &'a [f64],
    /// Master joint readings.
    pub master_q: &'a [f64],
    /// Latest obstacle observations (any number, zero included).
    pub obstacles: &'a [ObstacleObservation],
}

/// Why a step produced no torque. The controller's state is left as it was before the step.
#[derive(Debug, Clone, Error, PartialEq)]
#[non_exhaustive]
pub enum StepError {
    #[error("{what}: expected {required} entries, got {given}")]
    SizeMismatch {
        what: &'static str,
        given: usize,
        required: usize,
    },
    #[error("{what}[{index}] is not finite ({value}); the reading is rejected")]
    NonFiniteInput {
        what: &'static str,
        index: usize,
        value: f64,
    },
    #[error("the model failed at this state: {0}")]
    Model(#[from] ModelError),
    #[error("the sensitivity step matrix is singular (column {0})")]
    SingularSensitivityStep(usize),
    #[error("the control torque came out non-finite at joint {index}; nothing is sent")]
    NonFiniteTorque { index: usize },
}

/// The controller's internal state: the PID integral, the optimal term, the sensitivities and
/// the master-velocity estimator's memory.
#[derive(Debug, Clone)]
pub struct ControllerState {
    /// q_I = ∫ e dt (m, m·s).
    pub q_i: DVector<f64>,
    /// τ_O (n).
    pub tau_o: DVector<f64>,
    /// Error of the previous tick, for the trapezoidal integral (m).
    pub previous_error: Option<([f64; 3], f64)>,
    /// Target-velocity estimator.
    pub estimator: VelocityEstimator,
    /// Ticks taken.
    pub ticks: u64,
}

/// What a step returns: the torque and what a log needs.
#[derive(Debug, Clone)]
pub struct StepReport {
    /// Joint torques to apply (n), finite and within the effort limits.
    pub tau: DVector<f64>,
    /// τ_O used in this torque (n).
    pub tau_o: DVector<f64>,
    /// Slave target on the task axes (m, m).
    pub target: [f64; 3],
    /// Target velocity estimate (m/s).
    pub target_velocity: [f64; 3],
    /// Slave tool position on the task axes (m).
    pub tool: [f64; 3],
    /// e = target − tool (m).
    pub error: [f64; 3],
    /// |e| (m).
    pub error_norm: f64,
    /// I_a at this state.
    pub objective: f64,
    /// ∇_τO I_a = (∂I_a/∂ξ) S (n); zero with the optimal term off.
    pub gradient: DVector<f64>,
    /// Clearance of each link to the nearest obstacle (n, m): distance from the obstacle centre to
    /// the link segment minus obstacle radius and link half-width; +∞ with no obstacle.
    pub clearance: DVector<f64>,
    /// Joints whose torque was cut to the effort limit in this step.
    pub saturated_joints: usize,
    /// Whether some |q_i − center_i| ≥ q*_i (the barrier is then on its quadratic continuation).
    pub limit_violation: bool,
    /// Largest |S| entry after the step.
    pub max_abs_sensitivity: f64,
    /// Whether S was scaled back to the sensitivity limit in this step.
    pub sensitivity_clamped: bool,
    /// Obstacles used, and rejected for non-finite values.
    pub obstacles_used: usize,
    pub obstacles_rejected: usize,
    /// Age of the oldest obstacle observation used (s); 0 with none.
    pub oldest_obstacle_age: f64,
}

/// The paper's synchronization controller for one slave and one master.
pub struct Controller {
    closed_loop: ClosedLoop,
    master: Box<dyn Kinematics + Send + Sync>,
    map: MasterMap,
    state: ControllerState,
    sensitivity: SensitivityIntegrator,
    dual: RobotData<Dual<DERIVATIVE_CHUNK>>,
    dual_q: Vec<Dual<DERIVATIVE_CHUNK>>,
    obstacles: Vec<ObstacleObservation>,
    report: StepReport,
    saved_q_i: DVector<f64>,
}

/// Obstacles held per step; more are ignored beyond this many (preallocated).
pub const MAX_OBSTACLES: usize = 32;

impl Controller {
    /// A controller for `slave` driven by `master`, with S(0) = 0, τ_O(0) = 0, q_I(0) = 0.
    pub fn new(
        slave: RobotModel,
        master: Box<dyn Kinematics + Send + Sync>,
        params: ControllerParams,
    ) -> Result<Self, ParamError> {
        let n = slave.dof();
        let m = params.task_dim();
        let map = MasterMap::from_params(&params);
        let estimator = VelocityEstimator::new(params.master_velocity_filter);
        let dual = RobotData::new(&slave);
        let closed_loop = ClosedLoop::new(slave, params)?;
        Ok(Self {
            closed_loop,
            master,
            map,
            state: ControllerState {
                q_i: DVector::zeros(m),
                tau_o: DVector::zeros(n),
                previous_error: None,
                estimator,
                ticks: 0,
            },
            sensitivity: SensitivityIntegrator::new(n, m),
            dual,
            dual_q: vec![Dual::constant(0.0); n],
            obstacles: Vec::with_capacity(MAX_OBSTACLES),
            report: StepReport {
                tau: DVector::zeros(n),
                tau_o: DVector::zeros(n),
                target: [0.0; 3],
                target_velocity: [0.0; 3],
                tool: [0.0; 3],
                error: [0.0; 3],
                error_norm: 0.0,
                objective: 0.0,
                gradient: DVector::zeros(n),
                clearance: DVector::from_element(n, f64::INFINITY),
                saturated_joints: 0,
                limit_violation: false,
                max_abs_sensitivity: 0.0,
                sensitivity_clamped: false,
                obstacles_used: 0,
                obstacles_rejected: 0,
                oldest_obstacle_age: 0.0,
            },
            saved_q_i: DVector::zeros(m),
        })
    }

    pub fn params(&self) -> &ControllerParams {
        self.closed_loop.params()
    }

    pub fn model(&self) -> &RobotModel {
        self.closed_loop.model()
    }

    pub fn state(&self) -> &ControllerState {
        &self.state
    }

    /// The sensitivities S ((2n + m) × n).
    pub fn sensitivities(&self) -> &nalgebra::DMatrix<f64> {
        &self.sensitivity.s
    }

    /// ∇_τO I_a by a pass along S_q, then the implicit-trapezoid step of S; returns I_a.
    fn trapezoid_step(
        &mut self,
        input: &StepInput,
        target: &[f64; 3],
        target_velocity: &[f64; 3],
        h: f64,
    ) -> Result<f64, StepError> {
        let n = input.q.len();
        let mut objective = 0.0;
        for start in (0..n).step_by(DERIVATIVE_CHUNK) {
            let width = DERIVATIVE_CHUNK.min(n - start);
            for i in 0..n {
                let mut eps = [0.0; DERIVATIVE_CHUNK];
                for d in 0..width {
                    eps[d] = self.sensitivity.s[(i, start + d)];
                }
                self.dual_q[i] = seeded(input.q[i], eps);
            }
            let s = &self.sensitivity.s;
            lift_kinematics(
                self.closed_loop.model(),
                self.closed_loop.data(),
                |k, i| if k < width { s[(i, start + k)] } else { 0.0 },
                Lift::Points,
                &mut self.dual,
            );
            let params = self.closed_loop.params();
            let value =
                objective_terms(params, &self.dual, &self.dual_q, target, &self.obstacles).total();
            objective = value.re;
            for d in 0..width {
                self.report.gradient[start + d] = derivative(&value, d);
            }
        }
        let lin = self.closed_loop.linearize_at_torque(
            target,
            target_velocity,
            input.q,
            input.v,
            self.state.q_i.as_slice(),
            self.state.tau_o.as_slice(),
        )?;
        self.sensitivity
            .step(lin, h)
            .map_err(StepError::SingularSensitivityStep)?;
        Ok(objective)
    }

    /// One pass along S for Ṡ and ∇_τO I_a, then the implicit–explicit step of S; returns I_a.
    fn imex_step(
        &mut self,
        input: &StepInput,
        target: &[f64; 3],
        target_velocity: &[f64; 3],
        h: f64,
    ) -> Result<f64, StepError> {
        let rates = self.closed_loop.sensitivity_rates_at_torque(
            target,
            target_velocity,
            input.q,
            input.v,
            self.state.q_i.as_slice(),
            self.state.tau_o.as_slice(),
            &self.sensitivity.s,
            &self.obstacles,
        )?;
        self.report.gradient.copy_from(&rates.gradient);
        self.sensitivity
            .step_imex(&rates.stiff, &rates.rate_v, h)
            .map_err(StepError::SingularSensitivityStep)?;
        Ok(rates.objective)
    }

    /// Switches the optimal term on or off at run time (an operator granting or withdrawing the
    /// slave's autonomy). Switching it on starts the sensitivities from S = 0; switching it off
    /// sets τ_O to zero, as in the PID-only baseline.
    pub fn set_optimal_term(&mut self, on: bool) {
        let params = self.closed_loop.params_mut();
        if params.optimal_term != on {
            params.optimal_term = on;
            self.sensitivity.reset();
            self.state.tau_o.fill(0.0);
        }
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        self.state.q_i.fill(0.0);
        self.state.tau_o.fill(0.0);
        self.state.previous_error = None;
        self.state.estimator.reset();
        self.state.ticks = 0;
        self.sensitivity.reset();
    }

    /// A reading of `required` finite entries, checked as the model layer checks its vectors.
    fn check(what: &'static str, x: &[f64], required: usize) -> Result<(), StepError> {
        crate::error::check_vector(what, x, required).map_err(|e| match e {
            ModelError::SizeMismatch {
                what,
                given,
                required,
            } => StepError::SizeMismatch {
                what,
                given,
                required,
            },
            ModelError::NonFinite { what, index, value } => {
                StepError::NonFiniteInput { what, index, value }
            }
            other => StepError::Model(other),
        })
    }

    /// One control tick: reads the slave, the master and the obstacles, returns the torques.
    ///
    /// Order: the target and its velocity from the master; the error and the trapezoidal update
    /// of q_I; τ = Jᵀ F + τ_O; then, with the optimal term on, ∇_τO I_a = (∂I_a/∂ξ) S at the
    /// current S, the sensitivity step of the chosen [`SensitivityScheme`] with A and B at the
    /// measured state, and τ_O ← τ_O − h Γ ∇ (explicit Euler). Torques are cut to the effort
    /// limits. On any error the state is left unchanged and no torque is returned.
    pub fn step(&mut self, input: &StepInput) -> Result<&StepReport, StepError> {
        let n = self.closed_loop.model().dof();
        Self::check("slave q", input.q, n)?;
        Self::check("slave v", input.v, n)?;
        Self::check("master q", input.master_q, self.master.dof())?;
        if !input.time.is_finite() {
            return Err(StepError::NonFiniteInput {
                what: "time",
                index: 0,
                value: input.time,
            });
        }
        let m = self.map.dim;
        let h = self.closed_loop.params().period;
        let optimal = self.closed_loop.params().optimal_term;

        // Obstacles: finite ones only, at most MAX_OBSTACLES.
        self.obstacles.clear();
        let mut rejected = 0;
        let mut oldest: f64 = 0.0;
        for o in input.obstacles {
            let finite = o.position.iter().all(|x| x.is_finite())
                && o.radius.is_finite()
                && o.stamp.is_finite();
            if finite && self.obstacles.len() < MAX_OBSTACLES {
                oldest = oldest.max(input.time - o.stamp);
                self.obstacles.push(*o);
            } else {
                rejected += 1;
            }
        }

        // Master side.
        let target = self
            .map
            .target_from_joints(self.master.as_ref(), input.master_q);
        let mut estimator = self.state.estimator;
        let target_velocity = estimator.update(input.time, &target);

        // Error and the PID integral (trapezoid between ticks).
        self.closed_loop.kinematics(input.q);
        let mut error = [0.0; 3];
        let mut tool = [0.0; 3];
        for k in 0..m {
            tool[k] = self.closed_loop.data().tool_position[self.map.axes[k]];
            error[k] = target[k] - tool[k];
        }
        self.saved_q_i.copy_from(&self.state.q_i);
        if let Some((previous, t0)) = self.state.previous_error {
            let dt = input.time - t0;
            for k in 0..m {
                self.state.q_i[k] += 0.5 * dt * (previous[k] + error[k]);
            }
        }

        // τ = Jᵀ F + τ_O.
        self.closed_loop.torque_at_kinematics(
            &target,
            &target_velocity,
            input.v,
            self.state.q_i.as_slice(),
            self.state.tau_o.as_slice(),
        );
        let mut saturated = 0;
        for (j, effort) in self.closed_loop.model().effort_limits().enumerate() {
            let t = self.closed_loop.torque[j];
            if !t.is_finite() {
                self.state.q_i.copy_from(&self.saved_q_i);
                return Err(StepError::NonFiniteTorque { index: j });
            }
            self.report.tau[j] = if t.abs() > effort {
                saturated += 1;
                t.signum() * effort
            } else {
                t
            };
        }
        self.report.tau_o.copy_from(&self.state.tau_o);

        // Objective, its gradient along S, the sensitivity step and the gradient flow.
        let scheme = self.closed_loop.params().sensitivity_scheme;
        let mut clamped = false;
        let objective = if !optimal {
            let params = self.closed_loop.params();
            objective_terms(
                params,
                self.closed_loop.data(),
                input.q,
                &target,
                &self.obstacles,
            )
            .total()
        } else {
            let result = match scheme {
                SensitivityScheme::ImplicitTrapezoid => {
                    self.trapezoid_step(input, &target, &target_velocity, h)
                }
                SensitivityScheme::ImplicitExplicit => {
                    self.imex_step(input, &target, &target_velocity, h)
                }
            };
            let objective = match result {
                Ok(objective) => objective,
                Err(e) => {
                    self.state.q_i.copy_from(&self.saved_q_i);
                    return Err(e);
                }
            };
            let params = self.closed_loop.params();
            clamped = self.sensitivity.clamp(params.sensitivity_limit);
            for j in 0..n {
                self.state.tau_o[j] -= h * params.gamma[j] * self.report.gradient[j];
            }
            objective
        };

        // Clearances and limits, for the log.
        let params = self.closed_loop.params();
        let data = self.closed_loop.data();
        for i in 0..n {
            let mut c = f64::INFINITY;
            for o in &self.obstacles {
                let d = segment_distance(&o.position, &data.link_start[i], &data.link_end[i]);
                c = c.min(d - o.radius - params.link_radius);
            }
            self.report.clearance[i] = c;
        }
        let limit_violation =
            (0..n).any(|i| (input.q[i] - params.joint_center[i]).abs() >= params.joint_limit[i]);

        self.state.estimator = estimator;
        self.state.previous_error = Some((error, input.time));
        self.state.ticks += 1;
        let r = &mut self.report;
        r.target = target;
        r.target_velocity = target_velocity;
        r.tool = tool;
        r.error = error;
        r.error_norm = error[..m].iter().map(|e| e * e).sum::<f64>().sqrt();
        r.objective = objective;
        r.saturated_joints = saturated;
        r.limit_violation = limit_violation;
        r.max_abs_sensitivity = self.sensitivity.max_abs();
        r.sensitivity_clamped = clamped;
        r.obstacles_used = self.obstacles.len();
        r.obstacles_rejected = rejected;
        r.oldest_obstacle_age = oldest;
        Ok(&self.report)
    }
}
