//! The numbers that summarize one run (the `runs` entries of `summary.json`).

use serde::Serialize;

use crate::stats::percentile;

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
    pub max_abs_tau_o_nm: f64,
    pub max_abs_sensitivity: f64,
    /// Ticks where some torque was cut to its effort limit.
    pub saturated_ticks: u64,
    /// Ticks where S was scaled back to the sensitivity limit.
    pub sensitivity_clamped_ticks: u64,
    /// Ticks where the controller rejected its input (the previous torque was held).
    pub rejected_steps: u64,
    /// Ticks where the method relaxed its safety constraints (the CBF filter's slack).
    pub constraints_relaxed_ticks: u64,
    pub controller_step_ns: StepTimes,
    pub wall_s: f64,
}

/// Accumulates a [`RunSummary`] tick by tick (preallocated; no allocation per tick).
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
    relaxed: u64,
    step_ns: Vec<f64>,
    ticks: u64,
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
            relaxed: 0,
            step_ns: Vec::with_capacity(ticks),
            ticks: 0,
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub fn tick(
        &mut self,
        t: f64,
        error_norm: f64,
        clearance: &[f64],
        q: &[f64],
        tau: &[f64],
        tau_o: &[f64],
        sensitivity: f64,
        saturated: bool,
        clamped: bool,
        rejected: bool,
        relaxed: bool,
        step_ns: f64,
    ) {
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
        self.max_abs_sensitivity = self.max_abs_sensitivity.max(sensitivity);
        self.saturated += saturated as u64;
        self.clamped += clamped as u64;
        self.rejected += rejected as u64;
        self.relaxed += relaxed as u64;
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
        let max = self.step_ns.last().copied().unwrap_or(f64::NAN);
        RunSummary {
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
            max_abs_sensitivity: self.max_abs_sensitivity,
            saturated_ticks: self.saturated,
            sensitivity_clamped_ticks: self.clamped,
            rejected_steps: self.rejected,
            constraints_relaxed_ticks: self.relaxed,
            controller_step_ns: StepTimes { p50, p99, max },
            wall_s,
        }
    }
}
