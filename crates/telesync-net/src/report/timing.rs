//! timing.json: the controller loop's timing over a run, from `controller.csv` (one row per
//! tick whose torque was computed) and the robot's count of ticks it held an older torque.
//! Every timing is a set of percentiles in µs; a deadline is missed by a tick without a torque
//! or with one sent later than the robot's wait ([`COMMAND_WAIT`] of the period).

use serde::Serialize;
use telesync_sim::stats::percentile;

use super::columns::Logs;
use crate::nodes::robot::COMMAND_WAIT;

/// Percentiles of a timing (µs).
#[derive(Debug, Clone, Serialize)]
pub struct Percentiles {
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
    pub samples: usize,
}

impl Percentiles {
    pub fn of_ns(values: &mut [f64]) -> Self {
        let p50 = percentile(values, 50.0) / 1e3;
        let p99 = percentile(values, 99.0) / 1e3;
        Self {
            p50_us: p50,
            p99_us: p99,
            max_us: values.last().copied().unwrap_or(f64::NAN) / 1e3,
            samples: values.len(),
        }
    }
}

/// The controller loop's timing over a run.
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    pub period_us: f64,
    pub ticks: u64,
    /// Ticks whose torque was computed (the others had no fresh joint state).
    pub ticks_computed: usize,
    /// How late the loop woke after each absolute deadline: the period jitter.
    pub wake_late: Percentiles,
    /// From a joint state's time-stamp at the robot (its publication) to the time-stamp of the
    /// torque computed from it (handed to Zenoh).
    pub state_to_torque: Percentiles,
    /// The same to when the torque's publication returned (the send included).
    pub state_to_torque_sent: Percentiles,
    /// Where the time goes: from the state's time-stamp to its arrival in Zenoh's callback in
    /// the controller's process, and to the controller's loop holding it.
    pub state_received: Percentiles,
    pub state_taken: Percentiles,
    /// The controller step alone.
    pub step: Percentiles,
    /// Ticks with no torque, or one computed after the robot stopped waiting for it.
    pub missed_deadlines: u64,
    /// Ticks on which the robot applied a torque older than the state it had just published.
    pub robot_held_older_torque: u64,
}

impl Timing {
    /// The timing of a run of `ticks` of period `h` (s) from its logs; `held_older` ticks on
    /// which the robot applied a torque older than its state.
    pub(super) fn of(logs: &Logs, ticks: u64, h: f64, held_older: u64) -> Self {
        let (ctrl, c) = (&logs.ctrl, &logs.cc);
        let column = |i: usize| ctrl.rows.iter().map(|r| r[i]).collect::<Vec<f64>>();
        let mut latency = column(c.latency_ns);
        let window_ns = COMMAND_WAIT * h * 1e9;
        let late = latency.iter().filter(|l| **l > window_ns).count() as u64;
        let missing = ticks.saturating_sub(ctrl.rows.len() as u64);
        Timing {
            period_us: h * 1e6,
            ticks,
            ticks_computed: ctrl.rows.len(),
            wake_late: Percentiles::of_ns(&mut column(c.wake_late_ns)),
            state_to_torque: Percentiles::of_ns(&mut column(c.torque_stamped_ns)),
            state_to_torque_sent: Percentiles::of_ns(&mut latency),
            state_received: Percentiles::of_ns(&mut column(c.state_received_ns)),
            state_taken: Percentiles::of_ns(&mut column(c.state_taken_ns)),
            step: Percentiles::of_ns(&mut column(c.step_ns)),
            missed_deadlines: late + missing,
            robot_held_older_torque: held_older,
        }
    }
}
