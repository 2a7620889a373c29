//! The two per-tick logs a run's results are joined from, `robot.csv` and `controller.csv`,
//! with the indices of the columns the join reads (the first of each vector's columns, as
//! `q0` for q). A missing column is an error that names it.

use std::path::Path;

use anyhow::Result;

use super::Table;

/// Column indices of `robot.csv`.
pub(super) struct RobotColumns {
    pub q: usize,
    pub tick: usize,
    pub tau: usize,
    pub braked: usize,
    /// How many ticks older than the state the torque the robot applied was (−1 before any).
    pub command_tick: usize,
}

/// Column indices of `controller.csv`.
pub(super) struct ControllerColumns {
    pub tick: usize,
    pub mode: usize,
    pub error: usize,
    pub error_norm: usize,
    pub tau_o: usize,
    pub sensitivity: usize,
    pub saturated: usize,
    pub clamped: usize,
    pub step_ns: usize,
    pub latency_ns: usize,
    pub wake_late_ns: usize,
    pub state_received_ns: usize,
    pub state_taken_ns: usize,
    pub torque_stamped_ns: usize,
    pub guarded: usize,
    pub tau_o_at_bound: usize,
    pub resets: usize,
    pub relaxed: usize,
    pub target: usize,
    pub tool: usize,
}

/// The robot's and the controller's logs of a run, read.
pub(super) struct Logs {
    pub robot: Table,
    pub ctrl: Table,
    pub rc: RobotColumns,
    pub cc: ControllerColumns,
}

impl Logs {
    /// Reads `robot.csv` and `controller.csv` in `dir`.
    pub fn read(dir: &Path) -> Result<Self> {
        let robot = Table::read(&dir.join("robot.csv"))?;
        let ctrl = Table::read(&dir.join("controller.csv"))?;
        let rc = RobotColumns {
            q: robot.col("q0")?,
            tick: robot.col("tick")?,
            tau: robot.col("tau0")?,
            braked: robot.col("braked")?,
            command_tick: robot.col("command_tick")?,
        };
        let cc = ControllerColumns {
            tick: ctrl.col("tick")?,
            mode: ctrl.col("mode")?,
            error: ctrl.col("error0")?,
            error_norm: ctrl.col("error_norm")?,
            tau_o: ctrl.col("tau_o0")?,
            sensitivity: ctrl.col("max_abs_sensitivity")?,
            saturated: ctrl.col("saturated")?,
            clamped: ctrl.col("clamped")?,
            step_ns: ctrl.col("step_ns")?,
            latency_ns: ctrl.col("latency_ns")?,
            wake_late_ns: ctrl.col("wake_late_ns")?,
            state_received_ns: ctrl.col("state_received_ns")?,
            state_taken_ns: ctrl.col("state_taken_ns")?,
            torque_stamped_ns: ctrl.col("torque_stamped_ns")?,
            guarded: ctrl.col("guarded")?,
            tau_o_at_bound: ctrl.col("tau_o_at_bound")?,
            resets: ctrl.col("resets")?,
            relaxed: ctrl.col("relaxed")?,
            target: ctrl.col("target0")?,
            tool: ctrl.col("tool0")?,
        };
        Ok(Self {
            robot,
            ctrl,
            rc,
            cc,
        })
    }
}
