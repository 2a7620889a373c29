//! The results of an on-line run, from the robot's and the controller's per-tick logs: the
//! run's `log.csv`, `summary.json` with the keys `telesync run` writes, and `timing.json`.
//!
//! Clearances are against the true obstacle positions and the plant's true joints, as
//! `telesync run` computes them, so the two runs compare directly.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use nalgebra::Vector3;
use serde::Serialize;
use serde_json::json;
use telesync_core::control::{segment_distance, StepReport};
use telesync_core::kinematics::forward_kinematics;
use telesync_core::RobotData;
use telesync_plot::{SeriesFolder, TickRow};
use telesync_sim::methods::Method;
use telesync_sim::scenario::ExperimentSetup;
use telesync_sim::stats::percentile;
use telesync_sim::summary::{SummaryAccumulator, TickSample};
use telesync_sim::RunSummary;

use crate::nodes::robot::COMMAND_WAIT;

/// A CSV of numbers with a header line.
pub struct Table {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Table {
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let mut lines = text.lines();
        let columns: Vec<String> = lines
            .next()
            .with_context(|| format!("{}: empty", path.display()))?
            .split(',')
            .map(str::to_string)
            .collect();
        let mut rows = Vec::new();
        for (i, line) in lines.enumerate() {
            let row: Result<Vec<f64>, _> = line.split(',').map(str::parse::<f64>).collect();
            match row {
                Ok(r) if r.len() == columns.len() => rows.push(r),
                // A node killed mid-line leaves a last partial row: it is not used.
                _ => {
                    if i + 2 < text.lines().count() {
                        bail!(
                            "{}:{}: expected {} numbers",
                            path.display(),
                            i + 2,
                            columns.len()
                        );
                    }
                }
            }
        }
        Ok(Self { columns, rows })
    }

    /// Index of column `name`.
    pub fn col(&self, name: &str) -> Result<usize> {
        self.columns
            .iter()
            .position(|c| c == name)
            .with_context(|| format!("no column {name}"))
    }
}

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

/// What a run wrote.
pub struct RunResults {
    pub summary: RunSummary,
    pub timing: Timing,
    pub written: Vec<PathBuf>,
    /// Why the results do not describe the run asked for (summary.json's `incomplete`); empty
    /// for a complete run.
    pub problems: Vec<String>,
}

/// What the supervisor of a run knows about how it went, beyond the nodes' logs.
#[derive(Debug, Clone, Default)]
pub struct RunStatus {
    /// Stopped (Ctrl-C) before its end.
    pub interrupted: bool,
    /// Why the run did not do what it was asked (a brake on a late torque without a fault, a
    /// controller step that failed).
    pub problems: Vec<String>,
}

/// Why `s` does not describe the whole run asked for, as `telesync run` words it.
fn incomplete(label: &str, s: &RunSummary) -> Option<String> {
    if s.interrupted {
        return Some(format!(
            "the {label} run was interrupted after {} of {} ticks",
            s.ticks, s.ticks_planned
        ));
    }
    (!s.completed).then(|| {
        format!(
            "the {label} run did not complete: the robot ran {} of {} ticks",
            s.ticks, s.ticks_planned
        )
    })
}

/// Writes `text` to `path` through a temporary name, so a failure leaves no complete-looking
/// file.
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let partial = path.with_extension("partial");
    std::fs::write(&partial, text)
        .with_context(|| format!("cannot write {}", partial.display()))?;
    std::fs::rename(&partial, path).with_context(|| format!("cannot write {}", path.display()))
}

/// Which run of `telesync run` an on-line run is: the scenario's method, or its τ_O = 0
/// comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunKind {
    /// The scenario's method: keyed `optimal` in summary.json whatever the method, as
    /// `telesync run` keys its main run.
    Main(Method),
    /// The PID-only comparison (`--pid-only`): keyed `pid_only`.
    PidOnly,
}

impl RunKind {
    /// The run's key in summary.json's `runs` and `paper_outcomes`.
    pub fn key(self) -> &'static str {
        match self {
            RunKind::Main(_) => "optimal",
            RunKind::PidOnly => "pid_only",
        }
    }

    /// The method the controller ran.
    pub fn method(self) -> Method {
        match self {
            RunKind::Main(m) => m,
            RunKind::PidOnly => Method::PidOnly,
        }
    }
}

/// The paper's claims about one run, under the keys `telesync run` writes for it.
fn paper_outcomes(kind: RunKind, s: &RunSummary) -> serde_json::Value {
    let key = kind.key();
    let mut outcomes = serde_json::Map::new();
    outcomes.insert(
        format!("{key}_error_below_10mm"),
        json!(s.max_error_m_after_transient < 0.01),
    );
    match kind {
        RunKind::Main(_) => outcomes.insert(format!("{key}_no_collision"), json!(!s.collided)),
        RunKind::PidOnly => outcomes.insert(
            format!("{key}_link2_collides"),
            json!(s.collision_links.contains(&2)),
        ),
    };
    outcomes.insert(
        format!("{key}_joint_limits_respected"),
        json!(s.joint_limits_respected),
    );
    serde_json::Value::Object(outcomes)
}

/// Joins `robot.csv` and `controller.csv` in `dir` into log.csv, summary.json and timing.json.
/// `figures` draws the figures (after log.csv, before summary.json, which is written last).
/// summary.json has `telesync run`'s keys: `completed`, `interrupted`, and the paper's outcomes
/// only for a complete run, else `incomplete` (why not).
#[allow(clippy::too_many_arguments)]
pub fn write_results(
    setup: &ExperimentSetup,
    dir: &Path,
    kind: RunKind,
    figures: bool,
    camera: &str,
    ticks: u64,
    wall_s: f64,
    online: serde_json::Value,
    status: RunStatus,
) -> Result<RunResults> {
    let robot = Table::read(&dir.join("robot.csv"))?;
    let ctrl = Table::read(&dir.join("controller.csv"))?;
    let n = setup.slave.dof();
    let m = setup.params.task_dim();
    let h = setup.params.period;
    let (rq, rt, rtau, rbraked, rlag) = (
        robot.col("q0")?,
        robot.col("tick")?,
        robot.col("tau0")?,
        robot.col("braked")?,
        robot.col("command_tick")?,
    );
    let (ct, cmode, cerr, cnorm, ctau_o, csens, csat, cclamp, cstep, clat, cwake) = (
        ctrl.col("tick")?,
        ctrl.col("mode")?,
        ctrl.col("error0")?,
        ctrl.col("error_norm")?,
        ctrl.col("tau_o0")?,
        ctrl.col("max_abs_sensitivity")?,
        ctrl.col("saturated")?,
        ctrl.col("clamped")?,
        ctrl.col("step_ns")?,
        ctrl.col("latency_ns")?,
        ctrl.col("wake_late_ns")?,
    );
    let (creceived, ctaken, cstamped) = (
        ctrl.col("state_received_ns")?,
        ctrl.col("state_taken_ns")?,
        ctrl.col("torque_stamped_ns")?,
    );
    let (cguard, cbound, creset, crelax) = (
        ctrl.col("guarded")?,
        ctrl.col("tau_o_at_bound")?,
        ctrl.col("resets")?,
        ctrl.col("relaxed")?,
    );
    // The controller's report of each tick as far as the summary reads it; a tick without a
    // torque of its own (the robot held an older one) is counted in timing.json, not here.
    let mut report = StepReport::new(n);
    let by_tick: HashMap<u64, &Vec<f64>> = ctrl.rows.iter().map(|r| (r[ct] as u64, r)).collect();
    let mut summary = SummaryAccumulator::new(
        n,
        ticks as usize,
        setup.transient,
        &setup.params.joint_center,
    );
    if status.interrupted {
        summary.interrupt();
    }
    let mut data = RobotData::<f64>::new(&setup.slave);
    let mut clearance = vec![f64::INFINITY; n];
    let mut last: Option<&Vec<f64>> = None;
    let log_path = dir.join("log.csv");
    let partial = log_path.with_extension("partial");
    let mut log = BufWriter::new(
        File::create(&partial).with_context(|| format!("cannot create {}", partial.display()))?,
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
    writeln!(log, "{}", header.join(","))?;
    let mut held_older = 0;
    let zeros = vec![0.0; n.max(m)];
    let (tg, tl) = (ctrl.col("target0")?, ctrl.col("tool0")?);
    let label = match kind {
        RunKind::Main(Method::Paper | Method::ClosestPoint) => "optimal term on".to_string(),
        RunKind::Main(other) => other.to_string(),
        RunKind::PidOnly => "τ_O = 0".to_string(),
    };
    let mut series = SeriesFolder::new(&label, n);
    for r in &robot.rows {
        let t = r[0];
        let q = &r[rq..rq + n];
        forward_kinematics(&setup.slave, &mut data, q);
        for i in 0..n {
            clearance[i] = setup
                .obstacles
                .iter()
                .map(|o| {
                    let p: Vector3<f64> = o.position(t);
                    segment_distance(&p, &data.link_start[i], &data.link_end[i])
                        - o.radius
                        - setup.params.link_radius
                })
                .fold(f64::INFINITY, f64::min);
        }
        let current = by_tick.get(&(r[rt] as u64)).copied();
        if current.is_some() {
            last = current;
        }
        if r[rlag] > 0.0 {
            held_older += 1;
        }
        let (err, norm, tau_o, sens): (&[f64], f64, &[f64], f64) = match last {
            Some(c) => (
                &c[cerr..cerr + m],
                c[cnorm],
                &c[ctau_o..ctau_o + n],
                c[csens],
            ),
            None => (&zeros[..m], 0.0, &zeros[..n], 0.0),
        };
        report.max_abs_sensitivity = sens;
        report.saturated_joints = current.map_or(0, |c| c[csat] as usize);
        report.sensitivity_clamped = current.is_some_and(|c| c[cclamp] > 0.0);
        report.guarded_joints = current.map_or(0, |c| c[cguard] as usize);
        report.tau_o_at_bound = current.map_or(0, |c| c[cbound] as usize);
        report.optimal_term_resets = last.map_or(0, |c| c[creset] as u64);
        report.constraints_relaxed = current.is_some_and(|c| c[crelax] > 0.0);
        summary.tick(&TickSample {
            t,
            error_norm: norm,
            clearance: &clearance,
            q,
            tau: &r[rtau..rtau + n],
            tau_o,
            step: Ok(&report),
            step_ns: current.map_or(0.0, |c| c[cstep]),
        });
        // The figures start at the controller's first tick (before it, no target is known).
        if let (true, Some(c)) = (figures, last) {
            let row = TickRow {
                t,
                q,
                target: &c[tg..tg + m],
                tool: &c[tl..tl + m],
                error: err,
                clearance: &clearance,
            };
            series.push(&row, || {
                let mut chain = vec![[data.link_start[0].x, data.link_start[0].y]];
                chain.extend(data.link_end.iter().map(|p| [p.x, p.y]));
                let obstacles = setup
                    .obstacles
                    .iter()
                    .map(|o| {
                        let p = o.position(t);
                        ([p.x, p.y], o.radius)
                    })
                    .collect();
                (chain, obstacles)
            });
        }
        let mut row = vec![t];
        row.extend_from_slice(q);
        if let Some(c) = last {
            row.extend_from_slice(&c[tg..tg + m]);
            row.extend_from_slice(&c[tl..tl + m]);
        } else {
            row.extend(std::iter::repeat_n(f64::NAN, 2 * m));
        }
        row.extend_from_slice(err);
        row.extend_from_slice(&r[rtau..rtau + n]);
        row.extend_from_slice(tau_o);
        row.extend_from_slice(&clearance);
        let mode = last.map_or(2.0, |c| c[cmode]);
        let text: Vec<String> = row.iter().map(|x| format!("{x:.9e}")).collect();
        writeln!(
            log,
            "{},{},{}",
            text.join(","),
            mode as u8,
            r[rbraked] as u8
        )?;
    }
    log.flush()?;
    drop(log);
    std::fs::rename(&partial, &log_path)
        .with_context(|| format!("cannot write {}", log_path.display()))?;
    let mut written = vec![log_path];
    if figures {
        written.extend(crate::figures::draw(setup, dir, &series.finish())?);
    }
    let duration = ticks as f64 * h;
    let summary = summary.finish(
        kind.method().has_optimal_term(),
        camera,
        duration,
        &setup.params.joint_limit,
        wall_s,
    );

    let column = |i: usize| ctrl.rows.iter().map(|r| r[i]).collect::<Vec<f64>>();
    let mut latency = column(clat);
    let window_ns = COMMAND_WAIT * h * 1e9;
    let late = latency.iter().filter(|l| **l > window_ns).count() as u64;
    let missing = ticks.saturating_sub(ctrl.rows.len() as u64);
    let timing = Timing {
        period_us: h * 1e6,
        ticks,
        ticks_computed: ctrl.rows.len(),
        wake_late: Percentiles::of_ns(&mut column(cwake)),
        state_to_torque: Percentiles::of_ns(&mut column(cstamped)),
        state_to_torque_sent: Percentiles::of_ns(&mut latency),
        state_received: Percentiles::of_ns(&mut column(creceived)),
        state_taken: Percentiles::of_ns(&mut column(ctaken)),
        step: Percentiles::of_ns(&mut column(cstep)),
        missed_deadlines: late + missing,
        robot_held_older_torque: held_older,
    };
    let mut runs = serde_json::Map::new();
    runs.insert(kind.key().into(), serde_json::to_value(&summary)?);
    let label = match kind {
        RunKind::Main(_) => "on-line",
        RunKind::PidOnly => "on-line τ_O = 0",
    };
    let mut problems: Vec<String> = incomplete(label, &summary).into_iter().collect();
    problems.extend(status.problems);
    let completed = problems.is_empty();
    let mut doc = json!({
        "scenario": setup.name,
        "completed": completed,
        "interrupted": status.interrupted,
        "runs": runs,
        "online": online,
    });
    if completed {
        doc["paper_outcomes"] = paper_outcomes(kind, &summary);
    } else {
        doc["incomplete"] = json!(problems);
    }
    let summary_path = dir.join("summary.json");
    let timing_path = dir.join("timing.json");
    write_atomic(
        &timing_path,
        &(serde_json::to_string_pretty(&timing)? + "\n"),
    )?;
    write_atomic(&summary_path, &(serde_json::to_string_pretty(&doc)? + "\n"))?;
    Ok(RunResults {
        summary,
        timing,
        written: written
            .into_iter()
            .chain([timing_path, summary_path])
            .collect(),
        problems,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use telesync_sim::methods;

    /// The `optimal` flag of each method is what `telesync run` records for it: the built
    /// controller runs the paper's optimal term (paper, closest_point) or it does not.
    #[test]
    fn the_optimal_flag_is_the_methods() {
        let setup = crate::params::OnlineScenario::load(None).unwrap().setup;
        for method in Method::available_all() {
            let c = methods::build(
                method,
                setup.slave.clone(),
                &setup.params,
                &setup.safety_params(),
            )
            .unwrap();
            let runs_optimal_term =
                c.params().optimal_term && matches!(c.name(), "paper" | "closest_point");
            assert_eq!(
                RunKind::Main(method).method().has_optimal_term(),
                runs_optimal_term,
                "{method}"
            );
            assert_eq!(RunKind::Main(method).key(), "optimal");
        }
        assert!(!RunKind::PidOnly.method().has_optimal_term());
        assert_eq!(RunKind::PidOnly.key(), "pid_only");
    }
}
