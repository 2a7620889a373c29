//! The Cartesian PID every comparison method shares, and the step bookkeeping around it.
//!
//! τ_task = Jᵀ(q) (K_P e + K_D ė + K_I q_I) (+ G(q) with gravity compensation), e = X_target −
//! h(q), ė = Ẋ_target − J q̇, q_I = ∫ e dt by the trapezoid over the measured interval: the
//! paper's controller with τ_O = 0, term for term (the same `control_torque`). The potential
//! field adds its repulsion to τ_task; the CBF filter uses it as the nominal torque it stays
//! closest to. [`TaskPid`] also holds what every method's step does the same way: the input
//! checks, the obstacle selection, the effort cut and the report's clearances and limit flag.

use nalgebra::DVector;

use super::closed_loop::control_torque;
use super::{
    segment_distance, ControlInput, ControllerParams, ObstacleObservation, ParamError, StepError,
    StepReport, MAX_OBSTACLES, MAX_STEP_PERIODS,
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
    /// τ_task of the last [`TaskPid::track`] (n, N·m), before any effort cut.
    pub torque: DVector<f64>,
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
    /// The PID of `params` (its gains, task axes, period and gravity compensation) for `model`.
    pub fn new(model: RobotModel, params: ControllerParams) -> Result<Self, ParamError> {
        params.validate(model.dof())?;
        let n = model.dof();
        Ok(Self {
            data: RobotData::new(&model),
            model,
            params,
            integral: [0.0; 3],
            saved_integral: [0.0; 3],
            previous: None,
            obstacles: Vec::with_capacity(MAX_OBSTACLES),
            torque: DVector::zeros(n),
        })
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
        let h = self.check_input(input)?;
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
        let zeros = [0.0; super::closed_loop::MAX_DOF];
        control_torque(
            &self.params,
            &self.data,
            &input.target.position,
            &input.target.velocity,
            input.v,
            &self.integral[..m],
            &zeros[..self.model.dof()],
            self.torque.as_mut_slice(),
        );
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

    fn check_input(&self, input: &ControlInput) -> Result<f64, StepError> {
        let n = self.model.dof();
        let m = self.params.task_dim();
        let check = |what, x: &[f64], required| {
            crate::error::check_vector(what, x, required).map_err(StepError::from_reading)
        };
        check("slave q", input.q, n)?;
        check("slave v", input.v, n)?;
        check("target position", &input.target.position[..m], m)?;
        check("target velocity", &input.target.velocity[..m], m)?;
        if !input.time.is_finite() {
            return Err(StepError::NonFiniteInput {
                what: "time",
                index: 0,
                value: input.time,
            });
        }
        let period = self.params.period;
        match self.previous {
            None => Ok(period),
            Some((_, previous)) if input.time > previous => {
                Ok((input.time - previous).min(MAX_STEP_PERIODS * period))
            }
            Some((_, previous)) => Err(StepError::TimeNotIncreasing {
                time: input.time,
                previous,
            }),
        }
    }

    /// Keeps the finite observations, at most [`MAX_OBSTACLES`]; returns (rejected, oldest age).
    fn select_obstacles(
        &mut self,
        time: f64,
        observations: &[ObstacleObservation],
    ) -> (usize, f64) {
        super::obstacle::select_usable(time, observations, &mut self.obstacles)
    }

    /// Cuts `raw` (n, N·m) to the effort limits into `report.tau`; returns the number of joints
    /// cut, or an error naming the first non-finite entry.
    pub fn cut_to_effort(
        &self,
        raw: &DVector<f64>,
        report: &mut StepReport,
    ) -> Result<usize, StepError> {
        let mut saturated = 0;
        for (j, effort) in self.model.effort_limits().enumerate() {
            let t = raw[j];
            if !t.is_finite() {
                return Err(StepError::NonFiniteTorque { index: j });
            }
            report.tau[j] = if t.abs() > effort {
                saturated += 1;
                t.signum() * effort
            } else {
                t
            };
        }
        Ok(saturated)
    }

    /// Fills the report's tracking, clearance and limit fields for the tick of `tracking`.
    pub fn fill_report(&self, input: &ControlInput, tracking: &Tracking, report: &mut StepReport) {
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
