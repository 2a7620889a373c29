//! What teleop makes of a run once the nodes have stopped: each node's exit (a node that failed
//! on its own is an error), the `online` section of summary.json (faults fired, the robot's
//! brake, exits, every node's events), the problems that make the run incomplete (a brake
//! without a fault, failed controller steps), and the results written from the nodes' logs.

use anyhow::{bail, Result};
use serde_json::json;

use super::schedule::Watched;
use super::{events_path, Plan, TeleopArgs, TeleopOutcome};
use crate::events::read_events;
use crate::faults::Role;
use crate::report::{write_results, RunInfo, RunKind, RunStatus};

/// Each node's role, exit code and whether a fault killed it.
pub(super) type Exits = Vec<(Role, Option<i32>, bool)>;

/// Fails if a node that no fault killed exited other than with 0 (unless interrupted).
pub(super) fn check_exits(args: &TeleopArgs, exit: &Exits, interrupted: bool) -> Result<()> {
    for (role, code, killed) in exit {
        if !interrupted && !killed && *code != Some(0) {
            bail!(
                "the {} node failed (exit {:?}); see {}",
                role.name(),
                code,
                args.out
                    .join(format!("{}.events.csv", role.name()))
                    .display()
            );
        }
    }
    Ok(())
}

/// Writes the run's results; an incomplete run is an error that names why.
pub(super) fn summarise(
    args: &TeleopArgs,
    plan: &Plan,
    watched: &Watched,
    exit: Exits,
) -> Result<TeleopOutcome> {
    let setup = &plan.scenario.setup;
    let braked_at = read_events(&events_path(&args.out, Role::Robot))
        .unwrap_or_default()
        .iter()
        .find(|(_, e, _)| e == "brake")
        .map(|(t, _, _)| *t);
    let online = online_section(args, watched, &exit, braked_at);
    let status = run_status(args, watched.interrupted, braked_at);
    let run = RunInfo {
        kind: if args.pid_only {
            RunKind::PidOnly
        } else {
            RunKind::Main(setup.method)
        },
        figures: !args.no_figures && !watched.interrupted,
        camera: if setup.camera.mode == "vision" {
            "vision"
        } else {
            "true_position"
        },
        ticks: plan.ticks,
        wall_s: watched.wall_s,
    };
    let results = write_results(setup, &args.out, &run, online, status)?;
    if !results.problems.is_empty() {
        bail!(
            "the run did not complete: {}; results in {}",
            results.problems.join("; "),
            args.out.display()
        );
    }
    Ok(TeleopOutcome { results, exit })
}

/// summary.json's `online`: the faults fired, the robot's first brake, the exits, and each
/// node's events (without `start` and `end`; the error text where a log is unreadable).
fn online_section(
    args: &TeleopArgs,
    watched: &Watched,
    exit: &Exits,
    braked_at: Option<f64>,
) -> serde_json::Value {
    let events = |role: Role| -> serde_json::Value {
        match read_events(&events_path(&args.out, role)) {
            Ok(rows) => json!(rows
                .iter()
                .filter(|(_, e, _)| e != "start" && e != "end")
                .map(|(t, e, d)| json!({"t_s": t, "event": e, "detail": d}))
                .collect::<Vec<_>>()),
            Err(e) => json!(format!("{e:#}")),
        }
    };
    json!({
        "faults": watched.injected,
        "robot_braked_at_s": braked_at,
        "nodes": exit.iter().map(|(r, c, k)| json!({"role": r.name(), "exit_code": c, "killed_by_fault": k})).collect::<Vec<_>>(),
        "events": Role::ALL.iter().map(|r| (r.name().to_string(), events(*r))).collect::<serde_json::Map<_, _>>(),
    })
}

/// The problems of a run the nodes' logs do not show as such: a brake on a late torque without
/// a fault injected, and the controller's failed steps.
fn run_status(args: &TeleopArgs, interrupted: bool, braked_at: Option<f64>) -> RunStatus {
    let mut status = RunStatus {
        interrupted,
        problems: Vec::new(),
    };
    if let (Some(t), true) = (braked_at, args.faults.is_empty()) {
        status.problems.push(format!(
            "the run did not keep real time: the robot braked at {t:.3} s on a late torque (see {})",
            events_path(&args.out, Role::Robot).display()
        ));
    }
    let controller_events =
        read_events(&events_path(&args.out, Role::Controller)).unwrap_or_default();
    let failed_steps: Vec<f64> = controller_events
        .iter()
        .filter(|(_, e, _)| e == "step_failed")
        .map(|(t, _, _)| *t)
        .collect();
    if let Some(first) = failed_steps.first() {
        status.problems.push(format!(
            "the controller's step failed on {} ticks, the first at t = {first:.3} s (see {})",
            failed_steps.len(),
            events_path(&args.out, Role::Controller).display()
        ));
    }
    status
}
