//! The Cartesian PID every comparison method shares, and the step bookkeeping around it.
//!
//! τ_task = Jᵀ(q) (K_P e + K_D ė + K_I q_I) (+ G(q) with gravity compensation), e = X_target −
//! h(q), ė = Ẋ_target − J q̇, q_I = ∫ e dt by the trapezoid over the measured interval: the
//! paper's controller with τ_O = 0, term for term (the same `control_torque`). The potential
//! field adds its repulsion to τ_task; the CBF filter uses it as the nominal torque it stays
//! closest to. [`TaskPid`] also holds what every method's step does the same way: the input
//! checks ([`ControlInput::check`], shared with the paper's controller), the obstacle selection,
//! the report's clearances and limit flag, and the safety layer of the paper's controller
//! ([`SafetyParams`]) every method's torque goes through ([`TaskPid::finish`]):
//!
//!   τ = guard(cut(τ_method)),
//!
//! the method's torque cut to the effort limits, then the joint-limit guard
//! ([`super::LimitGuard`]), each entry checked finite. The paper's box on τ_O is not applied to
//! the other methods' avoidance torque τ_method − τ_task: it bounds the state of its gradient
//! flow (with the divergence monitor, against an optimizer running away), which the other
//! methods do not have; at its 25 % of the effort it leaves a CBF filter unable to hold a
//! static obstacle against the PID (the arm then passes 29 mm into it).
//! [`TaskPidMethod`] is the one [`SlaveController`] step of every method built on it.

use nalgebra::DVector;

use super::control_law::{control_torque, OperatingPoint, MAX_DOF};
use super::guard::{GuardAction, LimitGuard};
use super::{
    segment_distance, ControlInput, ControllerParams, ObstacleObservation, ParamError,
    SafetyParams, SlaveController, StepError, StepReport, StepStatus, MAX_OBSTACLES,
};
use crate::dynamics::gravity_at_kinematics;
use crate::kinematics::{forward_kinematics, tool_jacobian};
use crate::{RobotData, RobotModel};

/// The shared Cartesian PID with its integral, its kinematics buffers and the held obstacles.
#[derive(Debug, Clone)]
pub struct TaskPid {
    model: RobotModel,
    params: ControllerParams,
    data: RobotData<f64>,
    integral: [f64; 3],
    saved_integral: [f64; 3],
    previous: Option<([f64; 3], f64)>,
    obstacles: Vec<ObstacleObservation>,
    safety: SafetyParams,
    guard: LimitGuard,
    report: StepReport,
    /// τ_task of the last [`TaskPid::track`] (n, N·m), before any effort cut.
    pub torque: DVector<f64>,
    /// The method's torque τ_method for this tick (n, N·m), before [`TaskPid::finish`].
    pub command: DVector<f64>,
}

/// What [`TaskPid::track`] measured at one tick.
#[derive(Debug, Clone, Copy)]
pub struct Tracking {
    /// Step interval h (s).
    pub interval: f64,
    /// Tool position on the task axes (m).
    pub tool: [f64; 3],
    /// e = target − tool on the task axes (m).
    pub error: [f64; 3],
    /// Obstacles rejected (non-finite or beyond [`MAX_OBSTACLES`]).
    pub rejected: usize,
    /// Age of the oldest obstacle used (s).
    pub oldest: f64,
}

impl TaskPid {
    /// The PID of `params` (its gains, task axes, period and gravity compensation) for `model`,
    /// with the default safety layer of [`SafetyParams::for_model`].
    pub fn new(model: RobotModel, params: ControllerParams) -> Result<Self, ParamError> {
        let safety = SafetyParams::for_model(&model, &params);
        Self::with_safety(model, params, safety)
    }

    /// [`TaskPid::new`] with the given safety layer (validated against `model`).
    pub fn with_safety(
        model: RobotModel,
        params: ControllerParams,
        safety: SafetyParams,
    ) -> Result<Self, ParamError> {
        params.validate(model.dof())?;
        safety.validate(&model, &params)?;
        let n = model.dof();
        Ok(Self {
            data: RobotData::new(&model),
            guard: LimitGuard::new(&model, safety.limit_guard.clone()),
            safety,
            model,
            params,
            integral: [0.0; 3],
            saved_integral: [0.0; 3],
            previous: None,
            obstacles: Vec::with_capacity(MAX_OBSTACLES),
            report: StepReport::new(n),
            torque: DVector::zeros(n),
            command: DVector::zeros(n),
        })
    }

    /// The safety layer every torque goes through.
    pub fn safety(&self) -> &SafetyParams {
        &self.safety
    }

    /// The report of the last successful step.
    pub fn report(&self) -> &StepReport {
        &self.report
    }

    /// The same, for a method's own fields (such as [`StepReport::constraints_relaxed`]).
    pub fn report_mut(&mut self) -> &mut StepReport {
        &mut self.report
    }

    /// The range [lo, hi] (N·m) of the torque joint `j` can be sent after [`TaskPid::finish`]
    /// (before the guard): its effort limits, for a method that wants to choose within them.
    pub fn command_range(&self, j: usize) -> (f64, f64) {
        let effort = self.model.joints[j].limits.effort;
        (-effort, effort)
    }

    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// Kinematics (positions, axes, tool Jacobian) at the q of the last [`TaskPid::track`].
    pub fn data(&self) -> &RobotData<f64> {
        &self.data
    }

    /// The same buffers, for algorithms that continue from these kinematics (dynamics).
    pub fn data_mut(&mut self) -> &mut RobotData<f64> {
        &mut self.data
    }

    /// The obstacles held for this tick (finite, at most [`MAX_OBSTACLES`]).
    pub fn obstacles(&self) -> &[ObstacleObservation] {
        &self.obstacles
    }

    /// Back to q_I = 0 and no previous tick.
    pub fn reset(&mut self) {
        self.integral = [0.0; 3];
        self.previous = None;
    }

    /// Checks the input, selects the obstacles, runs the kinematics, updates q_I tentatively
    /// and computes τ_task into [`TaskPid::torque`]. Call [`TaskPid::commit`] once the step
    /// succeeds, [`TaskPid::rollback`] if it fails after this.
    pub fn track(&mut self, input: &ControlInput) -> Result<Tracking, StepError> {
        let previous = self.previous.map(|(_, t)| t);
        let h = input.check(
            self.model.dof(),
            self.params.task_dim(),
            self.params.period,
            previous,
        )?;
        let (rejected, oldest) = self.select_obstacles(input.time, input.obstacles);
        let m = self.params.task_dim();
        forward_kinematics(&self.model, &mut self.data, input.q);
        tool_jacobian(&self.model, &mut self.data);
        let mut tool = [0.0; 3];
        let mut error = [0.0; 3];
        for (k, &axis) in self.params.task_axes.iter().enumerate() {
            tool[k] = self.data.tool_position[axis];
            error[k] = input.target.position[k] - tool[k];
        }
        self.saved_integral = self.integral;
        if let Some((previous, _)) = self.previous {
            for k in 0..m {
                self.integral[k] += 0.5 * h * (previous[k] + error[k]);
            }
        }
        let zeros = [0.0; MAX_DOF];
        let point = OperatingPoint {
            target: &input.target,
            q: input.q,
            v: input.v,
            error_integral: &self.integral[..m],
            tau_o: &zeros[..self.model.dof()],
        };
        control_torque(&self.params, &self.data, &point, self.torque.as_mut_slice());
        if self.params.gravity_compensation {
            gravity_at_kinematics(&self.model, &mut self.data);
            self.torque += &self.data.tau;
        }
        Ok(Tracking {
            interval: h,
            tool,
            error,
            rejected,
            oldest,
        })
    }

    /// Accepts the tick of `tracking` at `time`.
    pub fn commit(&mut self, tracking: &Tracking, time: f64) {
        self.previous = Some((tracking.error, time));
    }

    /// Undoes the q_I update of the last [`TaskPid::track`].
    pub fn rollback(&mut self) {
        self.integral = self.saved_integral;
    }

    /// Anti-windup for a method that overrides τ_task this tick: keeps q_I at its value from
    /// before the last [`TaskPid::track`] (the error the method causes by holding the arm back
    /// is not integrated), as the paper's controller does while the joint-limit guard brakes.
    pub fn hold_integral(&mut self) {
        self.integral = self.saved_integral;
    }

    /// Keeps the finite observations, at most [`MAX_OBSTACLES`]; returns (rejected, oldest age).
    fn select_obstacles(
        &mut self,
        time: f64,
        observations: &[ObstacleObservation],
    ) -> (usize, f64) {
        super::obstacle::select_usable(time, observations, &mut self.obstacles)
    }

    /// The safety layer on [`TaskPid::command`] into the report's torque (see the module doc):
    /// τ_method cut to the effort limits, then the joint-limit guard at the measured (q, q̇);
    /// the report's `tau_o` gets τ_method − τ_task, and its other fields are filled for the
    /// tick of `tracking`. An error names the first non-finite entry (or the model's failure in
    /// the guard); the report is then not complete.
    pub fn finish(&mut self, input: &ControlInput, tracking: &Tracking) -> Result<(), StepError> {
        let mut saturated = 0;
        for (j, effort) in self.model.effort_limits().enumerate() {
            let t = self.command[j];
            if !t.is_finite() || !self.torque[j].is_finite() {
                return Err(StepError::NonFiniteTorque { index: j });
            }
            self.report.tau_o[j] = t - self.torque[j];
            self.report.tau[j] = if t.abs() > effort {
                saturated += 1;
                t.signum() * effort
            } else {
                t
            };
        }
        // The guard's own forward dynamics: the methods factor M (if at all) in buffers of
        // their own, and `data_mut` leaves these kinematics to them.
        let guarded = self.guard.apply(
            &self.model,
            &self.params,
            input.q,
            input.v,
            self.report.tau.as_mut_slice(),
        )?;
        if let Some(j) = self.report.tau.iter().position(|t| !t.is_finite()) {
            return Err(StepError::NonFiniteTorque { index: j });
        }
        self.fill_report(input, tracking, saturated, guarded);
        Ok(())
    }

    /// Fills the report's tracking, clearance, limit and safety fields for the tick of
    /// `tracking`.
    fn fill_report(
        &mut self,
        input: &ControlInput,
        tracking: &Tracking,
        saturated: usize,
        guarded: GuardAction,
    ) {
        let report = &mut self.report;
        report.saturated_joints = saturated;
        report.tau_o_at_bound = 0;
        report.guarded_joints = guarded.braking;
        report.guard_command_scale = guarded.command_scale;
        report.guard_saturated = guarded.saturated;
        report.status = if guarded.braking > 0 {
            StepStatus::LimitGuardActive
        } else {
            StepStatus::Normal
        };
        let m = self.params.task_dim();
        let n = self.model.dof();
        for i in 0..n {
            let mut c = f64::INFINITY;
            for o in &self.obstacles {
                let d = segment_distance(
                    &o.position,
                    &self.data.link_start[i],
                    &self.data.link_end[i],
                );
                c = c.min(d - o.radius - self.params.link_radius);
            }
            report.clearance[i] = c;
        }
        report.limit_violation = (0..n).any(|i| {
            (input.q[i] - self.params.joint_center[i]).abs() >= self.params.joint_limit[i]
        });
        report.target = input.target.position;
        report.target_velocity = input.target.velocity;
        report.tool = tracking.tool;
        report.error = tracking.error;
        report.error_norm = tracking.error[..m]
            .iter()
            .map(|e| e * e)
            .sum::<f64>()
            .sqrt();
        report.objective = report.error_norm * report.error_norm;
        report.obstacles_used = self.obstacles.len();
        report.obstacles_rejected = tracking.rejected;
        report.oldest_obstacle_age = tracking.oldest;
        report.step_interval = tracking.interval;
        report.max_abs_sensitivity = 0.0;
        report.sensitivity_clamped = false;
    }
}

/// An avoidance method built on the shared [`TaskPid`]: it says what torque it wants, and the
/// one [`SlaveController`] step below does the rest the same way for every such method (input
/// checks and tracking, the safety layer of [`TaskPid::finish`], the report, and the PID's
/// integral restored on error).
pub trait TaskPidMethod: Send {
    /// Short name of the method, for logs and summaries.
    fn name(&self) -> &'static str;
    fn pid(&self) -> &TaskPid;
    fn pid_mut(&mut self) -> &mut TaskPid;
    /// The method's torque for the tick of `tracking` into the PID's [`TaskPid::command`]
    /// (τ_task is in [`TaskPid::torque`]). On error the step returns it and sends nothing.
    fn command(&mut self, input: &ControlInput, tracking: &Tracking) -> Result<(), StepError>;
    /// After a successful step: the method's own report fields and counters.
    fn committed(&mut self) {}
    /// Back to the initial state, the PID's apart (reset by the step's `reset`).
    fn reset_method(&mut self) {}
}

impl<T: TaskPidMethod> SlaveController for T {
    fn name(&self) -> &'static str {
        TaskPidMethod::name(self)
    }

    fn model(&self) -> &RobotModel {
        self.pid().model()
    }

    fn params(&self) -> &ControllerParams {
        self.pid().params()
    }

    /// Tracking, the method's torque, the safety layer; on error the PID's integral is
    /// restored and no torque is returned.
    fn step(&mut self, input: &ControlInput) -> Result<&StepReport, StepError> {
        let tracking = self.pid_mut().track(input)?;
        let result = self
            .command(input, &tracking)
            .and_then(|()| self.pid_mut().finish(input, &tracking));
        match result {
            Ok(()) => {
                self.pid_mut().commit(&tracking, input.time);
                self.committed();
                Ok(self.pid().report())
            }
            Err(e) => {
                self.pid_mut().rollback();
                Err(e)
            }
        }
    }

    fn reset(&mut self) {
        self.pid_mut().reset();
        self.reset_method();
    }
}
