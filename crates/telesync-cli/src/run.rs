//! `telesync run`: the paper's experiment (or any scenario), its logs, summary and figures.
//!
//! The output folder always tells a complete run from an incomplete one: the files a previous
//! run wrote there are removed first, the logs are written in whole rows, and `summary.json` is
//! written last, atomically (a temporary file in the same folder, renamed). A run that failed
//! leaves no `summary.json`; one that was interrupted (Ctrl-C) or whose controller rejected
//! steps has one saying so (`completed: false`), without the paper's outcomes, and the command
//! exits with a failure status.
//!
//! The comparison run (τ_O = 0) shares nothing with the main run but the scenario: the two run at
//! once, one thread each, and their summaries are printed in order when both have ended. Ctrl-C
//! stops both.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{bail, Context, Result};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde_json::json;
use telesync_core::kinematics::forward_kinematics;
use telesync_core::RobotData;
use telesync_plot::{RunSeries, SeriesFolder, TickRow};
use telesync_sim::methods::Method;
use telesync_sim::{Experiment, RunSummary, Scenario};

use crate::log::CsvLog;

/// The files `run` writes besides its figures.
const FILES: [&str; 4] = [
    "log.csv",
    "log_pid_only.csv",
    "summary.json",
    "summary.json.tmp",
];

/// Set by Ctrl-C: the run stops before its next tick.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Removes what an earlier run wrote into `out` (only the files `run` itself writes).
fn remove_stale_outputs(out: &Path) -> Result<()> {
    telesync_plot::remove_stale_outputs(
        out,
        telesync_plot::figure_files().chain(FILES.map(String::from)),
    )?;
    Ok(())
}

/// Writes `value` to `path` atomically: a temporary file beside it, synced, then renamed.
fn write_json_atomically(path: &Path, value: &serde_json::Value) -> Result<()> {
    let temporary = path.with_extension("json.tmp");
    let text = serde_json::to_string_pretty(value)? + "\n";
    let written = (|| {
        use std::io::Write;
        let mut file = std::fs::File::create(&temporary)?;
        file.write_all(text.as_bytes())?;
        file.sync_all()?;
        std::fs::rename(&temporary, path)
    })();
    if written.is_err() {
        std::fs::remove_file(&temporary).ok();
    }
    written.with_context(|| format!("cannot write {}", path.display()))
}

/// Runs one pass of the experiment into `log_path`, collecting the figures' series; its progress
/// bar joins `bars`.
fn run_once(
    experiment: &Experiment,
    optimal: bool,
    log_path: &Path,
    label: &str,
    bars: &MultiProgress,
) -> Result<(RunSummary, RunSeries)> {
    let setup = &experiment.setup;
    let n = setup.slave.dof();
    let mut log = CsvLog::create(log_path, n, &setup.params.task_axes, setup.obstacles.len())?;
    let mut series = SeriesFolder::new(label, n);
    let mut data = RobotData::<f64>::new(&setup.slave);
    let bar = bars.add(ProgressBar::new(1000));
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix:>22} [{bar:40}] {percent:>3}% {elapsed_precise} {msg}",
        )
        .expect("a valid progress template")
        .progress_chars("=> "),
    );
    bar.set_prefix(format!("{} ({label})", setup.name));
    let mut camera = setup
        .obstacle_camera()
        .context("the scenario's [camera] section")?;
    let summary = experiment
        .run_method_until(
            if optimal {
                setup.method
            } else {
                Method::PidOnly
            },
            camera.as_mut(),
            &mut |r| {
                log.row(r).map_err(|e| format!("{e:#}"))?;
                series.push(
                    &TickRow {
                        t: r.t,
                        q: r.q,
                        target: r.target,
                        tool: r.tool,
                        error: r.error,
                        clearance: r.clearance,
                    },
                    || {
                        forward_kinematics(&setup.slave, &mut data, r.q);
                        let mut chain = vec![[data.link_start[0].x, data.link_start[0].y]];
                        chain.extend(data.link_end.iter().map(|p| [p.x, p.y]));
                        let obstacles = r
                            .truth
                            .iter()
                            .map(|(p, radius)| ([p.x, p.y], *radius))
                            .collect();
                        (chain, obstacles)
                    },
                );
                Ok(())
            },
            &mut |fraction| bar.set_position((fraction * 1000.0) as u64),
            &INTERRUPTED,
        )
        .with_context(|| format!("the {label} run failed"))?;
    bar.finish_and_clear();
    log.finish()?;
    Ok((summary, series.finish()))
}

fn print_summary(name: &str, label: &str, s: &RunSummary) {
    let clearances: Vec<String> = s
        .min_clearance_m
        .iter()
        .map(|c| format!("{:+.1}", 1e3 * c))
        .collect();
    let mut status = String::new();
    if s.interrupted {
        status = format!(
            "INTERRUPTED after {} of {} ticks; ",
            s.ticks, s.ticks_planned
        );
    }
    if s.rejected_steps > 0 {
        status += &format!(
            "REJECTED {} of {} steps, the first at t = {:.3} s ({}); ",
            s.rejected_steps,
            s.ticks,
            s.first_rejected_step_s.unwrap_or(f64::NAN),
            s.first_rejection_reason
                .as_deref()
                .unwrap_or("no reason given")
        );
    }
    if s.optimal_term_resets > 0 {
        // On a redundant arm the usual cause is a null space nothing holds (docs/decisions.md).
        status += &format!(
            "optimal term RESET {} time(s) by the divergence monitor (on a redundant arm, try \
             [controller] null_space_damping); ",
            s.optimal_term_resets
        );
    }
    // τ_O and S are the paper's; the other methods add their own torque (or none).
    let added = if s.optimal_term {
        format!(
            "max |τ_O| {:.3} N·m; max |S| {:.2}",
            s.max_abs_tau_o_nm, s.max_abs_sensitivity
        )
    } else if s.max_abs_tau_o_nm == 0.0 {
        "nothing added to the PID".to_string()
    } else {
        format!("max |{}| {:.3} N·m", s.added_torque, s.max_abs_tau_o_nm)
    };
    crate::outln!(
        "{name} [{label}, camera {}]: {status}max error after {:.0} s {:.2} mm (rms {:.2} mm); min clearance per link (mm) [{}]; {}; max |q| {:.2} rad ({}); {added}; step p50 {:.2} µs p99 {:.2} µs; {:.2} s wall",
        s.camera,
        s.transient_s,
        1e3 * s.max_error_m_after_transient,
        1e3 * s.rms_error_m_after_transient,
        clearances.join(", "),
        match s.first_collision_s {
            Some(t) => format!("COLLISION of link(s) {:?} first at {t:.2} s", s.collision_links),
            None => "no collision".to_string(),
        },
        s.max_abs_q_rad.iter().copied().fold(0.0, f64::max),
        if s.joint_limits_respected {
            "inside the joint limits"
        } else {
            "JOINT LIMIT REACHED"
        },
        s.controller_step_ns.p50 / 1e3,
        s.controller_step_ns.p99 / 1e3,
        s.wall_s,
    );
}

/// Why a run's results do not describe the run asked for, if they do not.
fn incomplete(label: &str, s: &RunSummary) -> Option<String> {
    if s.interrupted {
        return Some(format!(
            "the {label} run was interrupted after {} of {} ticks",
            s.ticks, s.ticks_planned
        ));
    }
    if s.rejected_steps > 0 {
        return Some(format!(
            "the {label} run: the controller rejected {} of {} steps, the first at t = {:.3} s ({})",
            s.rejected_steps,
            s.ticks,
            s.first_rejected_step_s.unwrap_or(f64::NAN),
            s.first_rejection_reason.as_deref().unwrap_or("no reason given"),
        ));
    }
    (!s.completed).then(|| format!("the {label} run did not complete"))
}

/// The paper's claims, as the runs measured them.
fn paper_outcomes(optimal: &RunSummary, pid: Option<&RunSummary>) -> serde_json::Value {
    let mut outcomes = serde_json::Map::new();
    let error_ok = |s: &RunSummary| s.max_error_m_after_transient < 0.01;
    outcomes.insert("optimal_error_below_10mm".into(), json!(error_ok(optimal)));
    outcomes.insert("optimal_no_collision".into(), json!(!optimal.collided));
    outcomes.insert(
        "optimal_joint_limits_respected".into(),
        json!(optimal.joint_limits_respected),
    );
    if let Some(p) = pid {
        outcomes.insert("pid_only_error_below_10mm".into(), json!(error_ok(p)));
        outcomes.insert(
            "pid_only_link2_collides".into(),
            json!(p.collision_links.contains(&2)),
        );
        outcomes.insert(
            "pid_only_joint_limits_respected".into(),
            json!(p.joint_limits_respected),
        );
    }
    serde_json::Value::Object(outcomes)
}

/// What a method other than the paper's is judged on (its collision, clearance, joint limits
/// and tracking), as the run measured it.
fn method_outcomes(method: Method, s: &RunSummary) -> serde_json::Value {
    let clearance = s
        .min_clearance_m
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    json!({
        "method": method.key(),
        "no_collision": !s.collided,
        "collision_links": s.collision_links,
        "min_clearance_mm": 1e3 * clearance,
        "joint_limits_respected": s.joint_limits_respected,
        "error_below_10mm": s.max_error_m_after_transient < 0.01,
        "max_abs_added_torque_nm": s.max_abs_tau_o_nm,
        "added_torque": s.added_torque,
    })
}

/// Draws the figures and the animation into `out`; returns the files written.
fn draw_figures(
    experiment: &Experiment,
    out: &Path,
    optimal: &RunSeries,
    pid: Option<&RunSeries>,
) -> Result<Vec<PathBuf>> {
    let transient = experiment.setup.transient;
    let limit = experiment
        .setup
        .params
        .joint_limit
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    telesync_plot::run_figures(out, optimal, pid, transient, limit)
        .map_err(|e| anyhow::anyhow!("drawing a figure failed: {e}"))
}

pub fn run(scenario: Option<&Path>, out: &Path, figures: bool, quiet: bool) -> Result<()> {
    let scenario = match scenario {
        Some(path) => Scenario::load(path)?,
        None => Scenario::paper(),
    };
    let experiment = Experiment::new(scenario.build()?);
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create the output folder {}", out.display()))?;
    remove_stale_outputs(out)?;
    // Without the handler Ctrl-C ends the process at once: the logs still end on a whole row.
    if let Err(e) = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::Relaxed)) {
        eprintln!("telesync: Ctrl-C will not stop the run cleanly: {e}");
    }
    let name = experiment.setup.name.clone();
    let mut written: Vec<PathBuf> = Vec::new();
    let mut runs = serde_json::Map::new();
    let mut problems = Vec::new();

    let log = out.join("log.csv");
    let main_label = match experiment.setup.method {
        Method::Paper | Method::ClosestPoint => "optimal term on".to_string(),
        other => other.to_string(),
    };
    let bars = if quiet {
        MultiProgress::with_draw_target(ProgressDrawTarget::hidden())
    } else {
        MultiProgress::new()
    };
    // The comparison run shares nothing with the main one: both run at once, one thread each.
    let pid_log = out.join("log_pid_only.csv");
    let (main_run, pid_run) = std::thread::scope(|scope| {
        let pid = experiment
            .setup
            .compare_pid_only
            .then(|| scope.spawn(|| run_once(&experiment, false, &pid_log, "τ_O = 0", &bars)));
        let main = run_once(&experiment, true, &log, &main_label, &bars);
        let pid = pid.map(|thread| {
            thread
                .join()
                .unwrap_or_else(|p| std::panic::resume_unwind(p))
        });
        (main, pid)
    });
    let (optimal, optimal_series) = main_run?;
    written.push(log);
    print_summary(&name, &main_label, &optimal);
    runs.insert("optimal".into(), serde_json::to_value(&optimal)?);
    problems.extend(incomplete(&main_label, &optimal));
    let mut pid = None;
    if let Some(pid_run) = pid_run {
        let (summary, series) = pid_run?;
        written.push(pid_log);
        print_summary(&name, "τ_O = 0", &summary);
        runs.insert("pid_only".into(), serde_json::to_value(&summary)?);
        problems.extend(incomplete("τ_O = 0", &summary));
        pid = Some((summary, series));
    }
    let interrupted = optimal.interrupted || pid.as_ref().is_some_and(|(p, _)| p.interrupted);
    if figures && !interrupted {
        written.extend(draw_figures(
            &experiment,
            out,
            &optimal_series,
            pid.as_ref().map(|(_, s)| s),
        )?);
    }
    let completed = problems.is_empty();
    let mut summary = json!({
        "scenario": name,
        "completed": completed,
        "interrupted": interrupted,
        "runs": runs,
    });
    let method = experiment.setup.method;
    if completed && method.has_optimal_term() {
        let outcomes = paper_outcomes(&optimal, pid.as_ref().map(|(p, _)| p));
        crate::outln!("paper outcomes: {}", serde_json::to_string(&outcomes)?);
        summary["paper_outcomes"] = outcomes;
    } else if completed {
        // The paper's claims are about its optimal term: another method is judged on its own.
        let outcomes = method_outcomes(method, &optimal);
        crate::outln!("{method} outcomes: {}", serde_json::to_string(&outcomes)?);
        summary["outcomes"] = outcomes;
    } else {
        summary["incomplete"] = json!(problems);
        let which = if method.has_optimal_term() {
            "paper outcomes"
        } else {
            "outcomes"
        };
        crate::outln!("{which} not claimed: {}", problems.join("; "));
    }
    let summary_path = out.join("summary.json");
    write_json_atomically(&summary_path, &summary)?;
    written.push(summary_path);
    crate::outln!(
        "wrote {}",
        written
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    if !completed {
        bail!("the run did not complete: {}", problems.join("; "));
    }
    Ok(())
}
