//! The controller's per-tick log (`--log`, CSV): one row per tick whose torque was sent, with
//! t, the robot's tick, the mode, target, tool and error (m task axes), |e|, τ and τ_O (n
//! joints), the step's report, and the tick's timings in ns from the joint state's time-stamp
//! at the robot (`latency_ns` to the torque's send returned, `state_received_ns`,
//! `state_taken_ns`, `torque_stamped_ns`), the step's own `step_ns` and `wake_late_ns`.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};
use telesync_core::control::StepReport;

use crate::protocol::Mode;

/// A tick's timings (ns; the state's are from its time-stamp at the robot).
pub(super) struct TickTimes {
    pub step_ns: i64,
    pub latency_ns: i64,
    pub wake_late_ns: i64,
    pub received_ns: i64,
    pub taken_ns: i64,
    pub stamped_ns: i64,
}

/// The log, or nothing without `--log`.
pub(super) struct TickLog {
    out: Option<BufWriter<File>>,
    /// Task dimension.
    m: usize,
}

impl TickLog {
    /// Creates the log at `path` with its header for `n` joints and `m` task axes.
    pub fn create(path: Option<&Path>, n: usize, m: usize) -> Result<Self> {
        let mut out = match path {
            Some(p) => Some(BufWriter::new(
                File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
            )),
            None => None,
        };
        if let Some(f) = &mut out {
            writeln!(f, "{}", header(n, m).join(","))?;
        }
        Ok(Self { out, m })
    }

    /// The row of the robot's tick `tick`, at `time` (s).
    pub fn row(
        &mut self,
        time: f64,
        tick: u64,
        mode: Mode,
        report: &StepReport,
        times: &TickTimes,
    ) -> Result<()> {
        let Some(f) = &mut self.out else {
            return Ok(());
        };
        let m = self.m;
        let mut row = format!("{time:.6},{tick},{}", mode as u8);
        let mut push = |x: f64| {
            use std::fmt::Write as _;
            let _ = write!(row, ",{x:.9e}");
        };
        report.target[..m].iter().for_each(|x| push(*x));
        report.tool[..m].iter().for_each(|x| push(*x));
        report.error[..m].iter().for_each(|x| push(*x));
        push(report.error_norm);
        report.tau.iter().for_each(|x| push(*x));
        report.tau_o.iter().for_each(|x| push(*x));
        push(report.objective);
        push(report.max_abs_sensitivity);
        writeln!(
            f,
            "{row},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            (report.saturated_joints > 0) as u8,
            report.sensitivity_clamped as u8,
            report.obstacles_used,
            report.guarded_joints,
            report.tau_o_at_bound,
            report.optimal_term_resets,
            report.constraints_relaxed as u8,
            times.step_ns,
            times.latency_ns,
            times.wake_late_ns,
            times.received_ns,
            times.taken_ns,
            times.stamped_ns,
        )?;
        Ok(())
    }

    pub fn flush(&mut self) -> Result<()> {
        if let Some(f) = &mut self.out {
            f.flush()?;
        }
        Ok(())
    }
}

/// The log's column names.
fn header(n: usize, m: usize) -> Vec<String> {
    let names = |s: &str, k: usize| (0..k).map(|i| format!("{s}{i}")).collect::<Vec<_>>();
    let mut header = vec!["t".to_string(), "tick".into(), "mode".into()];
    header.extend(names("target", m));
    header.extend(names("tool", m));
    header.extend(names("error", m));
    header.push("error_norm".into());
    header.extend(names("tau", n));
    header.extend(names("tau_o", n));
    for s in [
        "objective",
        "max_abs_sensitivity",
        "saturated",
        "clamped",
        "obstacles_used",
        "guarded",
        "tau_o_at_bound",
        "resets",
        "relaxed",
        "step_ns",
        "latency_ns",
        "wake_late_ns",
        "state_received_ns",
        "state_taken_ns",
        "torque_stamped_ns",
    ] {
        header.push(s.into());
    }
    header
}
