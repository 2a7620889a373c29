//! The divergence monitor of the optimal term, and the status a step reports.
//!
//! The gradient flow τ̇_O = −Γ ∇I_a is only as good as its model: when the closed loop leaves the
//! region where the sensitivities S describe it (a joint held by the limit guard, a target the arm
//! cannot reach, a model error), S and τ_O can run away. Three signs are watched, each sustained
//! over a time of its own (s, measured on the step intervals):
//!
//! - S scaled back to the sensitivity limit tick after tick ([`MonitorParams::clamped_time`]);
//! - τ_O pinned at its bound on some joint ([`MonitorParams::pinned_time`]);
//! - I_a rising tick after tick for [`MonitorParams::rise_time`] and grown by
//!   [`MonitorParams::rise_factor`] since the rise began (a target that moves makes I_a rise for
//!   a while; a diverging optimal term makes it grow without end);
//!
//! and, at once, a non-finite S or ∇I_a. On any of them the controller resets the optimal term
//! (S = 0, τ_O = 0) and reports [`StepStatus::OptimalTermReset`]; the run goes on under the PID
//! and the limit guard, and after [`MonitorParams::holdoff`] the optimal term starts afresh from
//! S = 0.

/// Why the monitor reset the optimal term.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResetReason {
    /// S was scaled back to the sensitivity limit for [`MonitorParams::clamped_time`].
    SensitivityClamped,
    /// τ_O stayed at its bound for [`MonitorParams::pinned_time`].
    OptimalTermPinned,
    /// I_a kept rising (see [`MonitorParams::rise_time`]).
    ObjectiveRising,
    /// S or ∇I_a came out non-finite.
    NonFinite,
}

/// What a step did besides the plain control law (MoveIt Servo's status, for a loop to log).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StepStatus {
    /// The paper's law, untouched.
    #[default]
    Normal,
    /// The limit guard changed the torque of at least one joint.
    LimitGuardActive,
    /// The monitor reset the optimal term in this step (the guard may also be active).
    OptimalTermReset(ResetReason),
    /// The optimal term is held off after a reset ([`MonitorParams::holdoff`]): τ_O = 0.
    OptimalTermHeld,
}

/// Thresholds of the divergence monitor.
#[derive(Debug, Clone, PartialEq)]
pub struct MonitorParams {
    /// Whether the monitor acts (on by default).
    pub enabled: bool,
    /// Time S may stay clamped, tick after tick (s).
    pub clamped_time: f64,
    /// Time τ_O may stay at its bound on some joint (s).
    pub pinned_time: f64,
    /// Time I_a may keep rising (s) before its growth is judged by `rise_factor`.
    pub rise_time: f64,
    /// Growth of I_a over a rise of `rise_time` that counts as divergence (> 1).
    pub rise_factor: f64,
    /// Time the optimal term stays off after a reset (s), so that the PID settles first.
    pub holdoff: f64,
}

impl Default for MonitorParams {
    /// 50 ms of clamped S, 0.5 s at the bound, a rise of 1 s by a factor of 10; 2 s off after
    /// a reset.
    fn default() -> Self {
        Self {
            enabled: true,
            clamped_time: 0.05,
            pinned_time: 0.5,
            rise_time: 1.0,
            rise_factor: 10.0,
            holdoff: 2.0,
        }
    }
}

impl MonitorParams {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), String> {
        for (name, value) in [
            ("clamped_time", self.clamped_time),
            ("pinned_time", self.pinned_time),
            ("rise_time", self.rise_time),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("{name} = {value} s: expected a finite time > 0"));
            }
        }
        if !(self.holdoff.is_finite() && self.holdoff >= 0.0) {
            return Err(format!(
                "holdoff = {} s: expected a finite time ≥ 0",
                self.holdoff
            ));
        }
        if !(self.rise_factor.is_finite() && self.rise_factor > 1.0) {
            return Err(format!(
                "rise_factor = {}: expected a finite factor > 1",
                self.rise_factor
            ));
        }
        Ok(())
    }
}

/// What the monitor sees in one step.
#[derive(Debug, Clone, Copy)]
pub struct Observation {
    /// The step interval (s).
    pub interval: f64,
    /// Whether S was clamped in this step.
    pub clamped: bool,
    /// Whether some |τ_O,i| is at its bound after this step.
    pub pinned: bool,
    /// I_a at this step.
    pub objective: f64,
    /// Whether S and ∇I_a are finite after this step.
    pub finite: bool,
}

/// The monitor's running times.
#[derive(Debug, Clone, Default)]
pub struct DivergenceMonitor {
    clamped_for: f64,
    pinned_for: f64,
    rising_for: f64,
    rise_start: f64,
    previous_objective: Option<f64>,
    held_for: f64,
    /// Resets since the controller started.
    pub resets: u64,
}

impl DivergenceMonitor {
    /// Takes one step's observation; returns the reason to reset the optimal term, if any (and
    /// then counts the reset and starts its times afresh).
    pub fn observe(&mut self, params: &MonitorParams, o: Observation) -> Option<ResetReason> {
        if !o.finite {
            // Not a judgement call: a non-finite S or gradient is reset whatever the settings.
            self.resets += 1;
            self.restart();
            self.held_for = params.holdoff;
            return Some(ResetReason::NonFinite);
        }
        if !params.enabled {
            return None;
        }
        let sustained = |flag: bool, time: &mut f64| {
            *time = if flag { *time + o.interval } else { 0.0 };
        };
        sustained(o.clamped, &mut self.clamped_for);
        sustained(o.pinned, &mut self.pinned_for);
        match self.previous_objective {
            Some(previous) if o.objective > previous => self.rising_for += o.interval,
            _ => {
                self.rising_for = 0.0;
                self.rise_start = o.objective;
            }
        }
        self.previous_objective = Some(o.objective);
        let reason = if self.clamped_for >= params.clamped_time {
            Some(ResetReason::SensitivityClamped)
        } else if self.pinned_for >= params.pinned_time {
            Some(ResetReason::OptimalTermPinned)
        } else if self.rising_for >= params.rise_time
            && o.objective > params.rise_factor * self.rise_start.max(f64::MIN_POSITIVE)
        {
            Some(ResetReason::ObjectiveRising)
        } else {
            None
        };
        if reason.is_some() {
            self.resets += 1;
            self.restart();
            self.held_for = params.holdoff;
        }
        reason
    }

    /// Whether the optimal term is held off after a reset; counts `interval` (s) off the hold.
    pub fn holding(&mut self, interval: f64) -> bool {
        let holding = self.held_for > 0.0;
        self.held_for = (self.held_for - interval).max(0.0);
        holding
    }

    /// Starts the running times afresh (the reset count stays).
    pub fn restart(&mut self) {
        self.clamped_for = 0.0;
        self.pinned_for = 0.0;
        self.rising_for = 0.0;
        self.previous_objective = None;
    }
}
