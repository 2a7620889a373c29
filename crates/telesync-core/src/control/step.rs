//! The seam every control loop meets: what one tick reads, what it returns, and the trait of a
//! controller with that step.
//!
//! A loop (the simulator, an on-line node, a Python script driving MuJoCo, a robot driver) fills a
//! [`ControlInput`] each period: the time, the slave's measured joint state, the slave's task-space
//! target ([`TaskTarget`], however it was produced: [`super::MasterTarget`] maps a master's joint
//! readings to one), and the obstacles the camera last saw. A [`SlaveController`] returns a
//! [`StepReport`]: the joint torques to apply (finite, within the effort limits) and what a log
//! needs. A step that cannot produce a torque returns a [`StepError`] and leaves the controller's
//! state as it was.

use nalgebra::DVector;
use thiserror::Error;

use super::monitor::StepStatus;
use super::obstacle::ObstacleObservation;
use super::params::ControllerParams;
use crate::{ModelError, RobotModel};

/// Longest interval one step integrates over, in nominal periods.
pub const MAX_STEP_PERIODS: f64 = 5.0;

/// The slave's target on the task axes at one tick.
///
/// Only the first m entries (m = number of task axes, in the order of
/// [`ControllerParams::task_axes`]) are read; the rest are ignored.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TaskTarget {
    /// Target tool position on the task axes (m).
    pub position: [f64; 3],
    /// Target tool velocity on the task axes (m/s); zero for a held target.
    pub velocity: [f64; 3],
}

impl TaskTarget {
    /// A target held still at `position` (m).
    pub fn still(position: [f64; 3]) -> Self {
        Self {
            position,
            velocity: [0.0; 3],
        }
    }
}

/// Everything one control tick reads.
#[derive(Debug, Clone, Copy)]
pub struct ControlInput<'a> {
    /// Time of the joint readings (s), on the clock the loop keeps; it must increase from tick to
    /// tick. The controller integrates over the measured interval (see [`super::Controller::step`]).
    pub time: f64,
    /// Slave joint positions (n, rad or m).
    pub q: &'a [f64],
    /// Slave joint velocities (n, rad/s or m/s).
    pub v: &'a [f64],
    /// The slave's task-space target.
    pub target: TaskTarget,
    /// Latest obstacle observations (any number, zero included; at most
    /// [`super::MAX_OBSTACLES`] are used, the rest are counted in
    /// [`StepReport::obstacles_rejected`]).
    pub obstacles: &'a [ObstacleObservation],
}

impl ControlInput<'_> {
    /// Checks the readings and the target of an n-joint slave on m task axes, and returns the
    /// interval h (s) this tick integrates over: the time since `previous` (the last accepted
    /// tick's time), at most [`super::MAX_STEP_PERIODS`] × `period`, or `period` on the first
    /// tick. Errors name the first size mismatch or non-finite entry, or a time that is not
    /// finite or does not increase. Every method's step starts with it.
    #[inline]
    pub fn check(
        &self,
        n: usize,
        m: usize,
        period: f64,
        previous: Option<f64>,
    ) -> Result<f64, StepError> {
        if self.q.len() == n && self.v.len() == n && m <= 3 {
            // The usual tick: every reading finite, which one sum finds without a branch an
            // entry (x · 0 is ±0 for a finite x and NaN otherwise); any other goes through the
            // checks in order, for the error that names the first bad entry.
            let (target, target_velocity) = (&self.target.position, &self.target.velocity);
            let joints = zeros_of_pairs(self.q, self.v);
            // The target's first m entries, the rest masked without a branch.
            let mut task = 0.0;
            for k in 0..3 {
                let x = target[k] * 0.0 + target_velocity[k] * 0.0;
                task += if k < m { x } else { 0.0 };
            }
            let zero = joints + task + self.time * 0.0;
            if zero == 0.0 {
                return self.interval(period, previous);
            }
        }
        self.check_in_order(n, m, period, previous)
    }

    /// [`ControlInput::check`] entry by entry, in the order of its errors.
    #[cold]
    #[inline(never)]
    fn check_in_order(
        &self,
        n: usize,
        m: usize,
        period: f64,
        previous: Option<f64>,
    ) -> Result<f64, StepError> {
        let check = |what, x: &[f64], required| {
            crate::error::check_vector(what, x, required).map_err(StepError::from_reading)
        };
        check("slave q", self.q, n)?;
        check("slave v", self.v, n)?;
        check("target position", &self.target.position[..m], m)?;
        check("target velocity", &self.target.velocity[..m], m)?;
        if !self.time.is_finite() {
            return Err(StepError::NonFiniteInput {
                what: "time",
                index: 0,
                value: self.time,
            });
        }
        self.interval(period, previous)
    }

    /// The interval h (s) of [`ControlInput::check`], from a finite time.
    #[inline(always)]
    fn interval(&self, period: f64, previous: Option<f64>) -> Result<f64, StepError> {
        match previous {
            None => Ok(period),
            Some(previous) if self.time > previous => {
                Ok((self.time - previous).min(MAX_STEP_PERIODS * period))
            }
            Some(previous) => Err(StepError::TimeNotIncreasing {
                time: self.time,
                previous,
            }),
        }
    }
}

/// Σ (a_i · 0 + b_i · 0) over the pairs of `a` and `b`: ±0 when every entry is finite, NaN
/// otherwise.
#[inline(always)]
fn zeros_of_pairs(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .fold(0.0, |sum, (a, b)| sum + a * 0.0 + b * 0.0)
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
    #[error("time {time} s does not come after the previous tick's {previous} s")]
    TimeNotIncreasing { time: f64, previous: f64 },
    #[error("the model failed at this state: {0}")]
    Model(#[from] ModelError),
    #[error("the sensitivity step matrix is singular (column {0})")]
    SingularSensitivityStep(usize),
    #[error("the control torque came out non-finite at joint {index}; nothing is sent")]
    NonFiniteTorque { index: usize },
}

impl StepError {
    /// A reading check's [`ModelError`] as the step's error: sizes and non-finite entries keep
    /// their own variants.
    pub fn from_reading(e: ModelError) -> Self {
        match e {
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
        }
    }
}

/// What a step returns: the torque and what a log needs.
#[derive(Debug, Clone)]
pub struct StepReport {
    /// Joint torques to apply (n, N·m or N), finite and within the effort limits, the limit
    /// guard's braking included.
    pub tau: DVector<f64>,
    /// τ_O used in this torque (n); zero for methods without an optimal term.
    pub tau_o: DVector<f64>,
    /// Slave target on the task axes (m), as given.
    pub target: [f64; 3],
    /// Target velocity on the task axes (m/s), as given.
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
    /// Whether the method had to relax its safety constraints in this step (the CBF filter's
    /// slack was needed, or its QP failed); always false for methods without constraints.
    pub constraints_relaxed: bool,
    /// Whether some |q_i − center_i| ≥ q*_i (the barrier is then on its quadratic continuation).
    pub limit_violation: bool,
    /// Largest |S| entry after the step.
    pub max_abs_sensitivity: f64,
    /// Whether S was scaled back to the sensitivity limit in this step.
    pub sensitivity_clamped: bool,
    /// Obstacles used in this step.
    pub obstacles_used: usize,
    /// Obstacles rejected for non-finite values or beyond [`super::MAX_OBSTACLES`].
    pub obstacles_rejected: usize,
    /// Age of the oldest obstacle observation used (s); 0 with none.
    pub oldest_obstacle_age: f64,
    /// The interval this step integrated over (s): the measured time since the previous tick,
    /// at most [`super::MAX_STEP_PERIODS`] periods; the nominal period on the first tick.
    pub step_interval: f64,
    /// What acted besides the paper's law in this step.
    pub status: StepStatus,
    /// Joints the limit guard braked in this step.
    pub guarded_joints: usize,
    /// Share λ of the command the guard kept beside its brake (1 where it is silent).
    pub guard_command_scale: f64,
    /// Whether the guard's brake did not fit the effort limits (outside its domain; the torque
    /// was cut to them).
    pub guard_saturated: bool,
    /// Joints whose τ_O the box |τ_O,i| ≤ τ_O,max,i held at its bound in this step.
    pub tau_o_at_bound: usize,
    /// Resets of the optimal term by the divergence monitor since the controller started.
    pub optimal_term_resets: u64,
}

impl StepReport {
    /// A report of zeros for an n-joint slave, no obstacle.
    pub fn new(n: usize) -> Self {
        Self {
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
            constraints_relaxed: false,
            limit_violation: false,
            max_abs_sensitivity: 0.0,
            sensitivity_clamped: false,
            obstacles_used: 0,
            obstacles_rejected: 0,
            oldest_obstacle_age: 0.0,
            step_interval: 0.0,
            status: StepStatus::Normal,
            guarded_joints: 0,
            guard_command_scale: 1.0,
            guard_saturated: false,
            tau_o_at_bound: 0,
            optimal_term_resets: 0,
        }
    }
}

/// A controller for the slave: one allocation-free step a tick.
///
/// The paper's [`super::Controller`] implements it; so can any other avoidance method, so that the
/// simulator, the on-line nodes and the bindings drive every method through the same step.
pub trait SlaveController: Send {
    /// Short name of the method, for logs and summaries.
    fn name(&self) -> &'static str;
    /// The slave model the controller was built for.
    fn model(&self) -> &RobotModel;
    /// The controller's parameters.
    fn params(&self) -> &ControllerParams;
    /// One control tick. On error no torque is returned and the state is unchanged.
    fn step(&mut self, input: &ControlInput) -> Result<&StepReport, StepError>;
    /// Back to the initial state.
    fn reset(&mut self);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The check's one sum over the readings gives what the checks entry by entry give, for 1,
    /// 3 and 8 joints: the interval for finite readings,
    /// and for a NaN or ±∞ in any entry, a size mismatch or a time that does not increase, the
    /// same error.
    #[test]
    fn the_one_sum_over_the_readings_gives_the_checks_entry_by_entry() {
        let period = 0.002;
        let mut outcomes = (0, 0);
        for (n, m) in [1, 3, 8]
            .into_iter()
            .flat_map(|n| (1..=3).map(move |m| (n, m)))
        {
            for bad in 0..(2 * n + 2 * m + 1) {
                for value in [0.25, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut q: Vec<f64> = (0..n).map(|i| 0.3 - 0.2 * i as f64).collect();
                    let mut v: Vec<f64> = (0..n).map(|i| 0.1 * i as f64 - 0.1).collect();
                    let mut target = TaskTarget {
                        position: [0.2, -0.3, 0.05],
                        velocity: [-0.0, 0.1, 0.2],
                    };
                    let mut time = 0.01;
                    match bad {
                        i if i < n => q[i] = value,
                        i if i < 2 * n => v[i - n] = value,
                        i if i < 2 * n + m => target.position[i - 2 * n] = value,
                        i if i < 2 * n + 2 * m => target.velocity[i - 2 * n - m] = value,
                        _ => time = value,
                    }
                    for (q_len, previous) in
                        [(n, None), (n, Some(0.008)), (n, Some(0.3)), (n - 1, None)]
                    {
                        let input = ControlInput {
                            time,
                            q: &q[..q_len],
                            v: &v,
                            target,
                            obstacles: &[],
                        };
                        let in_order = input.check_in_order(n, m, period, previous);
                        let checked = input.check(n, m, period, previous);
                        // NaN ≠ NaN: the errors compared by their message.
                        assert_eq!(
                            checked.clone().map(f64::to_bits).map_err(|e| e.to_string()),
                            in_order.map(f64::to_bits).map_err(|e| e.to_string()),
                            "n = {n}, m = {m}, entry {bad} = {value}, {previous:?}"
                        );
                        outcomes.0 += checked.is_ok() as usize;
                        outcomes.1 += checked.is_err() as usize;
                    }
                }
            }
        }
        // Finite readings: the first tick and an increasing time pass, the rest fail.
        let entries: usize = [1, 3, 8]
            .into_iter()
            .flat_map(|n| (1..=3).map(move |m| 2 * n + 2 * m + 1))
            .sum();
        assert_eq!(outcomes, (2 * entries, 14 * entries));
    }
}
