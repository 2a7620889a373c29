//! The numbers that summarize one run (the `runs` entries of `summary.json`).
//!
//! A run is `completed` when it ran every tick it was asked for and the controller produced a
//! torque at every one of them. Any rejected step makes it incomplete: at a rejected tick the
//! previous torque is held, so the arm was not under the controller being evaluated, and no
//! fraction of such ticks is small enough to leave the paper's outcomes meaningful (one rejected
//! tick at the closest approach decides a collision). An incomplete run says how many steps were
//! rejected, when the first was, and why.

use serde::Serialize;
use telesync_core::control::{StepError, StepReport};

use crate::stats::{largest, percentile};

/// Controller step timings (ns).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct StepTimes {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
}

/// One run's results. Clearance: distance from an obstacle centre to a link segment minus the
/// obstacle radius and the link half-width (m); negative means collision.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RunSummary {
    /// Every planned tick ran and no step was rejected: the results describe the run asked for.
    pub completed: bool,
    /// The run was stopped (Ctrl-C) before its last tick.
    pub interrupted: bool,
    /// Ticks the scenario asked for (`ticks` is those that ran).
    pub ticks_planned: u64,
    pub optimal_term: bool,
    pub camera: String,
    pub duration_s: f64,
    pub ticks: u64,
    pub transient_s: f64,
    pub max_error_m_after_transient: f64,
    pub rms_error_m_after_transient: f64,
    /// Per link, against the true obstacle positions.
    pub min_clearance_m: Vec<f64>,
    /// Time of each link's smallest clearance (s).
    pub min_clearance_time_s: Vec<f64>,
    pub collided: bool,
    pub first_collision_s: Option<f64>,
    /// 1-based indices of the links that collided.
    pub collision_links: Vec<usize>,
    pub max_abs_q_rad: Vec<f64>,
    pub joint_limit_rad: Vec<f64>,
    pub joint_limits_respected: bool,
    pub max_abs_tau_nm: f64,
    /// Largest entry of the torque the method adds to the PID (N·m), named by `added_torque`:
    /// τ_O for the paper's controller, the repulsive torque of the potential field, the CBF
    /// filter's correction.
    pub max_abs_tau_o_nm: f64,
    /// The controller's method (`paper`, `cbf`, …), where the run names it.
    pub method: Option<String>,
    /// What `max_abs_tau_o_nm` measures (see [`crate::methods::added_torque`]).
    pub added_torque: String,
    pub max_abs_sensitivity: f64,
    /// Ticks where some torque was cut to its effort limit.
    pub saturated_ticks: u64,
    /// Ticks where S was scaled back to the sensitivity limit.
    pub sensitivity_clamped_ticks: u64,
    /// Ticks where the controller rejected its input (the previous torque was held).
    pub rejected_steps: u64,
    /// Time of the first rejected step (s).
    pub first_rejected_step_s: Option<f64>,
    /// Why the controller rejected its first rejected step.
    pub first_rejection_reason: Option<String>,
    /// Ticks where the joint-limit guard braked some joint.
    pub limit_guard_ticks: u64,
    /// Ticks where τ_O was held at its bound on some joint.
    pub tau_o_at_bound_ticks: u64,
    /// Resets of the optimal term by the controller's divergence monitor.
    pub optimal_term_resets: u64,
    /// Ticks where the method relaxed its safety constraints (the CBF filter's slack).
    pub constraints_relaxed_ticks: u64,
    pub controller_step_ns: StepTimes,
    pub wall_s: f64,
}

impl RunSummary {
    /// The summary of a run of the controller named `controller` (its
    /// [`SlaveController::name`](telesync_core::control::SlaveController::name)): the method
    /// and what its added torque is.
    pub fn of_controller(self, controller: &str) -> Self {
        Self {
            method: Some(controller.to_string()),
            added_torque: crate::methods::added_torque(controller, self.optimal_term).to_string(),
            ..self
        }
    }
}

/// What one tick contributes to the summary (n joints).
#[derive(Debug, Clone, Copy)]
pub struct TickSample<'a> {
    /// Time (s).
    pub t: f64,
    /// |e| on the task axes (m).
    pub error_norm: f64,
    /// True clearance of each link (n, m).
    pub clearance: &'a [f64],
    /// True joint positions (n, rad).
    pub q: &'a [f64],
    /// Applied torque and its optimal part (n, N·m).
    pub tau: &'a [f64],
    pub tau_o: &'a [f64],
    /// The controller's step: its report, or why it produced no torque.
    pub step: Result<&'a StepReport, &'a StepError>,
    /// Duration of the step (ns).
    pub step_ns: f64,
}

/// Accumulates a [`RunSummary`] tick by tick (preallocated; nothing is allocated per tick but
/// the first rejection's reason).
#[derive(Debug, Clone)]
pub struct SummaryAccumulator {
    transient: f64,
    max_error: f64,
    sum_sq_error: f64,
    error_samples: u64,
    min_clearance: Vec<f64>,
    min_clearance_time: Vec<f64>,
    first_collision: Option<f64>,
    collided_links: Vec<bool>,
    max_abs_q: Vec<f64>,
    joint_center: Vec<f64>,
    max_abs_q_from_center: Vec<f64>,
    max_abs_tau: f64,
    max_abs_tau_o: f64,
    max_abs_sensitivity: f64,
    saturated: u64,
    clamped: u64,
    rejected: u64,
    first_rejection: Option<(f64, String)>,
    guarded: u64,
    at_bound: u64,
    resets: u64,
    relaxed: u64,
    step_ns: Vec<f64>,
    ticks: u64,
    ticks_planned: u64,
    interrupted: bool,
}

impl SummaryAccumulator {
    /// For n joints whose ranges are centred at `joint_center` (rad).
    pub fn new(n: usize, ticks: usize, transient: f64, joint_center: &[f64]) -> Self {
        Self {
            transient,
            max_error: 0.0,
            sum_sq_error: 0.0,
            error_samples: 0,
            min_clearance: vec![f64::INFINITY; n],
            min_clearance_time: vec![0.0; n],
            first_collision: None,
            collided_links: vec![false; n],
            max_abs_q: vec![0.0; n],
            joint_center: joint_center.to_vec(),
            max_abs_q_from_center: vec![0.0; n],
            max_abs_tau: 0.0,
            max_abs_tau_o: 0.0,
            max_abs_sensitivity: 0.0,
            saturated: 0,
            clamped: 0,
            rejected: 0,
            first_rejection: None,
            guarded: 0,
            at_bound: 0,
            resets: 0,
            relaxed: 0,
            step_ns: Vec::with_capacity(ticks),
            ticks: 0,
            ticks_planned: ticks as u64,
            interrupted: false,
        }
    }

    /// The run was stopped before its last tick.
    pub fn interrupt(&mut self) {
        self.interrupted = true;
    }

    /// Adds one tick.
    pub fn tick(&mut self, sample: &TickSample) {
        let TickSample {
            t,
            error_norm,
            clearance,
            q,
            tau,
            tau_o,
            step,
            step_ns,
        } = *sample;
        self.ticks += 1;
        if t >= self.transient {
            self.max_error = self.max_error.max(error_norm);
            self.sum_sq_error += error_norm * error_norm;
            self.error_samples += 1;
        }
        for (i, &c) in clearance.iter().enumerate() {
            if c < self.min_clearance[i] {
                self.min_clearance[i] = c;
                self.min_clearance_time[i] = t;
            }
            if c < 0.0 {
                self.collided_links[i] = true;
                self.first_collision.get_or_insert(t);
            }
        }
        for (i, x) in q.iter().enumerate() {
            self.max_abs_q[i] = self.max_abs_q[i].max(x.abs());
            self.max_abs_q_from_center[i] =
                self.max_abs_q_from_center[i].max((x - self.joint_center[i]).abs());
        }
        self.max_abs_tau = tau.iter().fold(self.max_abs_tau, |m, x| m.max(x.abs()));
        self.max_abs_tau_o = tau_o.iter().fold(self.max_abs_tau_o, |m, x| m.max(x.abs()));
        match step {
            Ok(report) => {
                self.max_abs_sensitivity = self.max_abs_sensitivity.max(report.max_abs_sensitivity);
                self.saturated += (report.saturated_joints > 0) as u64;
                self.clamped += report.sensitivity_clamped as u64;
                self.guarded += (report.guarded_joints > 0) as u64;
                self.at_bound += (report.tau_o_at_bound > 0) as u64;
                self.resets = self.resets.max(report.optimal_term_resets);
                self.relaxed += report.constraints_relaxed as u64;
            }
            Err(e) => {
                self.rejected += 1;
                if self.first_rejection.is_none() {
                    self.first_rejection = Some((t, e.to_string()));
                }
            }
        }
        if self.step_ns.len() < self.step_ns.capacity() {
            self.step_ns.push(step_ns);
        }
    }

    pub fn finish(
        mut self,
        optimal_term: bool,
        camera: &str,
        duration: f64,
        joint_limit: &[f64],
        wall_s: f64,
    ) -> RunSummary {
        let respected = self
            .max_abs_q_from_center
            .iter()
            .zip(joint_limit)
            .all(|(q, l)| q < l);
        let p50 = percentile(&mut self.step_ns, 50.0);
        let p99 = percentile(&mut self.step_ns, 99.0);
        let max = largest(&self.step_ns);
        let (first_rejected_step_s, first_rejection_reason) = self.first_rejection.unzip();
        RunSummary {
            completed: !self.interrupted && self.ticks == self.ticks_planned && self.rejected == 0,
            interrupted: self.interrupted,
            ticks_planned: self.ticks_planned,
            optimal_term,
            camera: camera.to_string(),
            duration_s: duration,
            ticks: self.ticks,
            transient_s: self.transient,
            max_error_m_after_transient: self.max_error,
            rms_error_m_after_transient: (self.sum_sq_error / self.error_samples.max(1) as f64)
                .sqrt(),
            min_clearance_m: self.min_clearance,
            min_clearance_time_s: self.min_clearance_time,
            collided: self.first_collision.is_some(),
            first_collision_s: self.first_collision,
            collision_links: self
                .collided_links
                .iter()
                .enumerate()
                .filter(|(_, c)| **c)
                .map(|(i, _)| i + 1)
                .collect(),
            max_abs_q_rad: self.max_abs_q,
            joint_limit_rad: joint_limit.to_vec(),
            joint_limits_respected: respected,
            max_abs_tau_nm: self.max_abs_tau,
            max_abs_tau_o_nm: self.max_abs_tau_o,
            method: None,
            added_torque: crate::methods::added_torque(
                if optimal_term { "paper" } else { "pid_only" },
                optimal_term,
            )
            .to_string(),
            max_abs_sensitivity: self.max_abs_sensitivity,
            saturated_ticks: self.saturated,
            sensitivity_clamped_ticks: self.clamped,
            rejected_steps: self.rejected,
            first_rejected_step_s,
            first_rejection_reason,
            limit_guard_ticks: self.guarded,
            tau_o_at_bound_ticks: self.at_bound,
            optimal_term_resets: self.resets,
            constraints_relaxed_ticks: self.relaxed,
            controller_step_ns: StepTimes { p50, p99, max },
            wall_s,
        }
    }
}
