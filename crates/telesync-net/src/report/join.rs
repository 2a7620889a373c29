//! The join of the two logs, one robot row (a tick of the plant) at a time: its clearances
//! against the true obstacles, the controller's row of that tick (or the last one before it),
//! the tick's sample for the summary, its point of the figures' series, and its row of
//! `log.csv` (t, q, target, tool, error, tau, tau_o, clearance per joint, mode, braked).
//!
//! Before the controller's first row the target and tool are NaN, the error and τ_O zero, and
//! the mode 2; the figures start at that first row. log.csv is written through
//! `log.partial`, renamed once complete.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use nalgebra::Vector3;
use telesync_core::control::{segment_distance, StepReport};
use telesync_core::kinematics::forward_kinematics;
use telesync_core::RobotData;
use telesync_plot::{SeriesFolder, TickRow};
use telesync_sim::methods::Method;
use telesync_sim::scenario::ExperimentSetup;
use telesync_sim::summary::{SummaryAccumulator, TickSample};

use super::columns::Logs;
use super::{RunInfo, RunKind};

/// What the join leaves for the summary, the figures and the timing.
pub(super) struct Joined {
    pub summary: SummaryAccumulator,
    pub series: SeriesFolder,
    /// Ticks on which the robot applied a torque older than the state it had just published.
    pub held_older: u64,
    pub log_path: PathBuf,
}

/// Joins the logs into `dir/log.csv`, the summary's samples and (with `run.figures`) the
/// figures' series.
pub(super) fn join(
    setup: &ExperimentSetup,
    dir: &Path,
    run: &RunInfo,
    logs: &Logs,
    interrupted: bool,
) -> Result<Joined> {
    let n = setup.slave.dof();
    let m = setup.params.task_dim();
    let mut summary = SummaryAccumulator::new(
        n,
        run.ticks as usize,
        setup.transient,
        &setup.params.joint_center,
    );
    if interrupted {
        summary.interrupt();
    }
    let mut log = LogFile::create(dir, n, m)?;
    let zeros = vec![0.0; n.max(m)];
    let label = match run.kind {
        RunKind::Main(Method::Paper | Method::ClosestPoint) => "optimal term on".to_string(),
        RunKind::Main(other) => other.to_string(),
        RunKind::PidOnly => "τ_O = 0".to_string(),
    };
    let mut ticks = TickJoin {
        setup,
        logs,
        // The controller's report of each tick as far as the summary reads it; a tick without
        // a torque of its own (the robot held an older one) is counted in timing.json, not here.
        by_tick: logs
            .ctrl
            .rows
            .iter()
            .map(|r| (r[logs.cc.tick] as u64, r))
            .collect(),
        zeros: &zeros,
        figures: run.figures,
        report: StepReport::new(n),
        data: RobotData::<f64>::new(&setup.slave),
        clearance: vec![f64::INFINITY; n],
        last: None,
        held_older: 0,
        summary,
        series: SeriesFolder::new(&label, n),
    };
    for r in &logs.robot.rows {
        ticks.row(r, &mut log)?;
    }
    Ok(Joined {
        log_path: log.finish()?,
        summary: ticks.summary,
        series: ticks.series,
        held_older: ticks.held_older,
    })
}

/// The controller's values a robot tick is joined with: those of the last controller row, or
/// zeros before the first.
struct Held<'a> {
    error: &'a [f64],
    error_norm: f64,
    tau_o: &'a [f64],
    sensitivity: f64,
}

/// The join's state from one robot row to the next.
struct TickJoin<'a> {
    setup: &'a ExperimentSetup,
    logs: &'a Logs,
    /// The controller's rows by tick.
    by_tick: HashMap<u64, &'a Vec<f64>>,
    zeros: &'a [f64],
    figures: bool,
    report: StepReport,
    data: RobotData<f64>,
    /// Per link (m): its distance to the nearest true obstacle, less both radii.
    clearance: Vec<f64>,
    /// The newest controller row up to this tick.
    last: Option<&'a Vec<f64>>,
    held_older: u64,
    summary: SummaryAccumulator,
    series: SeriesFolder,
}

impl<'a> TickJoin<'a> {
    /// One robot row: clearances, the controller's row, the summary, the figures, log.csv.
    fn row(&mut self, r: &'a [f64], log: &mut LogFile) -> Result<()> {
        let logs = self.logs;
        let rc = &logs.rc;
        let n = self.clearance.len();
        let t = r[0];
        let q = &r[rc.q..rc.q + n];
        let tau = &r[rc.tau..rc.tau + n];
        self.clearances(t, q);
        let current = self.by_tick.get(&(r[rc.tick] as u64)).copied();
        if current.is_some() {
            self.last = current;
        }
        if r[rc.command_tick] > 0.0 {
            self.held_older += 1;
        }
        let held = self.held();
        self.summarise(t, q, tau, current, &held);
        // The figures start at the controller's first tick (before it, no target is known).
        if let (true, Some(c)) = (self.figures, self.last) {
            self.plot(t, q, c, held.error);
        }
        let cc = &logs.cc;
        let m = self.setup.params.task_dim();
        log.row(&LogRow {
            t,
            q,
            target_tool: self
                .last
                .map(|c| (&c[cc.target..cc.target + m], &c[cc.tool..cc.tool + m])),
            error: held.error,
            tau,
            tau_o: held.tau_o,
            clearance: &self.clearance,
            mode: self.last.map_or(2.0, |c| c[cc.mode]),
            braked: r[rc.braked],
        })
    }

    /// The links at `q` and their clearances at time `t`.
    fn clearances(&mut self, t: f64, q: &[f64]) {
        let setup = self.setup;
        forward_kinematics(&setup.slave, &mut self.data, q);
        for i in 0..self.clearance.len() {
            self.clearance[i] = setup
                .obstacles
                .iter()
                .map(|o| {
                    let p: Vector3<f64> = o.position(t);
                    segment_distance(&p, &self.data.link_start[i], &self.data.link_end[i])
                        - o.radius
                        - setup.params.link_radius
                })
                .fold(f64::INFINITY, f64::min);
        }
    }

    fn held(&self) -> Held<'a> {
        let cc = &self.logs.cc;
        let (n, m) = (self.clearance.len(), self.setup.params.task_dim());
        match self.last {
            Some(c) => Held {
                error: &c[cc.error..cc.error + m],
                error_norm: c[cc.error_norm],
                tau_o: &c[cc.tau_o..cc.tau_o + n],
                sensitivity: c[cc.sensitivity],
            },
            None => Held {
                error: &self.zeros[..m],
                error_norm: 0.0,
                tau_o: &self.zeros[..n],
                sensitivity: 0.0,
            },
        }
    }

    /// The tick's sample for the summary; `current` is the controller's row of this very tick.
    fn summarise(
        &mut self,
        t: f64,
        q: &[f64],
        tau: &[f64],
        current: Option<&Vec<f64>>,
        held: &Held,
    ) {
        let cc = &self.logs.cc;
        let report = &mut self.report;
        report.max_abs_sensitivity = held.sensitivity;
        report.saturated_joints = current.map_or(0, |c| c[cc.saturated] as usize);
        report.sensitivity_clamped = current.is_some_and(|c| c[cc.clamped] > 0.0);
        report.guarded_joints = current.map_or(0, |c| c[cc.guarded] as usize);
        report.tau_o_at_bound = current.map_or(0, |c| c[cc.tau_o_at_bound] as usize);
        report.optimal_term_resets = self.last.map_or(0, |c| c[cc.resets] as u64);
        report.constraints_relaxed = current.is_some_and(|c| c[cc.relaxed] > 0.0);
        self.summary.tick(&TickSample {
            t,
            error_norm: held.error_norm,
            clearance: &self.clearance,
            q,
            tau,
            tau_o: held.tau_o,
            step: Ok(&self.report),
            step_ns: current.map_or(0.0, |c| c[cc.step_ns]),
        });
    }

    /// The tick's point of the figures' series, with the controller's row `c`.
    fn plot(&mut self, t: f64, q: &[f64], c: &[f64], error: &[f64]) {
        let (cc, m) = (&self.logs.cc, self.setup.params.task_dim());
        let row = TickRow {
            t,
            q,
            target: &c[cc.target..cc.target + m],
            tool: &c[cc.tool..cc.tool + m],
            error,
            clearance: &self.clearance,
        };
        let (data, obstacles) = (&self.data, &self.setup.obstacles);
        self.series.push(&row, || {
            let mut chain = vec![[data.link_start[0].x, data.link_start[0].y]];
            chain.extend(data.link_end.iter().map(|p| [p.x, p.y]));
            let obstacles = obstacles
                .iter()
                .map(|o| {
                    let p = o.position(t);
                    ([p.x, p.y], o.radius)
                })
                .collect();
            (chain, obstacles)
        });
    }
}

/// One row of log.csv.
struct LogRow<'r> {
    t: f64,
    q: &'r [f64],
    /// The controller's target and tool, NaN before its first row.
    target_tool: Option<(&'r [f64], &'r [f64])>,
    error: &'r [f64],
    tau: &'r [f64],
    tau_o: &'r [f64],
    clearance: &'r [f64],
    mode: f64,
    braked: f64,
}

/// log.csv, written as `log.partial` until complete.
struct LogFile {
    path: PathBuf,
    partial: PathBuf,
    out: BufWriter<File>,
    /// Task dimension (the target's, tool's and error's columns).
    m: usize,
}

impl LogFile {
    /// Creates `dir/log.partial` and writes the header for `n` joints and `m` task axes.
    fn create(dir: &Path, n: usize, m: usize) -> Result<Self> {
        let path = dir.join("log.csv");
        let partial = path.with_extension("partial");
        let mut out = BufWriter::new(
            File::create(&partial)
                .with_context(|| format!("cannot create {}", partial.display()))?,
        );
        let names = |s: &str, k: usize| (0..k).map(|i| format!("{s}{i}")).collect::<Vec<_>>();
        let mut header = vec!["t".to_string()];
        for (s, k) in [
            ("q", n),
            ("target", m),
            ("tool", m),
            ("error", m),
            ("tau", n),
            ("tau_o", n),
            ("clearance", n),
        ] {
            header.extend(names(s, k));
        }
        header.extend(["mode".to_string(), "braked".to_string()]);
        writeln!(out, "{}", header.join(","))?;
        Ok(Self {
            path,
            partial,
            out,
            m,
        })
    }

    fn row(&mut self, r: &LogRow) -> Result<()> {
        let mut row = vec![r.t];
        row.extend_from_slice(r.q);
        if let Some((target, tool)) = r.target_tool {
            row.extend_from_slice(target);
            row.extend_from_slice(tool);
        } else {
            row.extend(std::iter::repeat_n(f64::NAN, 2 * self.m));
        }
        row.extend_from_slice(r.error);
        row.extend_from_slice(r.tau);
        row.extend_from_slice(r.tau_o);
        row.extend_from_slice(r.clearance);
        let text: Vec<String> = row.iter().map(|x| format!("{x:.9e}")).collect();
        writeln!(
            self.out,
            "{},{},{}",
            text.join(","),
            r.mode as u8,
            r.braked as u8
        )?;
        Ok(())
    }

    /// Flushes and renames the log to `log.csv`; its path.
    fn finish(mut self) -> Result<PathBuf> {
        self.out.flush()?;
        drop(self.out);
        std::fs::rename(&self.partial, &self.path)
            .with_context(|| format!("cannot write {}", self.path.display()))?;
        Ok(self.path)
    }
}
