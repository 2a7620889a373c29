//! A run reports what it did: rejected steps (how many, when the first, why), an interrupted
//! run, and `completed` only for a run that ran every tick under the controller.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use telesync_sim::scenario::{ExperimentSetup, Scenario, PAPER_SCENARIO};
use telesync_sim::sensors::TruePositionCamera;
use telesync_sim::{Experiment, RunSummary};

/// The paper's experiment cut to 6 s (hold 3 s, approach 2 s, write until 5.9 s), the
/// true-position camera, one run, with `edit` applied to the text.
fn short(edit: &[(&str, &str)]) -> ExperimentSetup {
    let mut text = PAPER_SCENARIO
        .replacen("duration_s = 60.0", "duration_s = 6.0", 1)
        .replacen("write_end_s = 57.0", "write_end_s = 5.9", 1)
        .replacen("compare_pid_only = true", "compare_pid_only = false", 1);
    for (from, to) in edit {
        assert!(text.contains(from), "{from}");
        text = text.replacen(from, to, 1);
    }
    Scenario::parse(&text, Path::new("short.toml"))
        .unwrap()
        .build()
        .unwrap()
}

fn run(setup: ExperimentSetup, stop_after: Option<usize>) -> RunSummary {
    let experiment = Experiment::new(setup);
    let mut camera = TruePositionCamera::new(0.0, 1);
    let stop = AtomicBool::new(false);
    let mut ticks = 0;
    experiment
        .run_until(
            true,
            &mut camera,
            &mut |_| {
                ticks += 1;
                if Some(ticks) == stop_after {
                    stop.store(true, Ordering::Relaxed);
                }
                Ok(())
            },
            &mut |_| {},
            &stop,
        )
        .unwrap()
}

#[test]
fn a_run_that_ran_every_tick_under_the_controller_is_complete() {
    let s = run(short(&[]), None);
    assert!(s.completed && !s.interrupted);
    assert_eq!(
        (s.ticks, s.ticks_planned, s.rejected_steps),
        (3000, 3000, 0)
    );
    assert_eq!(s.first_rejected_step_s, None);
    assert_eq!(s.first_rejection_reason, None);
}

#[test]
fn encoders_reading_infinity_reject_every_step_and_the_run_says_so() {
    // The scenario refuses `noise_rad = inf`; a setup made in code can still ask for it.
    let mut setup = short(&[]);
    setup.encoders.noise_rad = f64::INFINITY;
    let s = run(setup, None);
    println!(
        "noise_rad = inf: {} of {} steps rejected, first at {:?} s: {:?}",
        s.rejected_steps, s.ticks, s.first_rejected_step_s, s.first_rejection_reason
    );
    assert!(!s.completed);
    assert_eq!(s.rejected_steps, s.ticks);
    assert_eq!(s.first_rejected_step_s, Some(0.0));
    assert!(s
        .first_rejection_reason
        .as_deref()
        .unwrap()
        .contains("not finite"));
}

#[test]
fn huge_gains_that_the_controller_rejects_are_counted_with_the_first_reason() {
    let s = run(
        short(&[("kp = [1000.0, 1000.0]", "kp = [1e300, 1e300]")]),
        None,
    );
    println!(
        "kp = 1e300: {} of {} steps rejected, first at {:?} s: {:?}",
        s.rejected_steps, s.ticks, s.first_rejected_step_s, s.first_rejection_reason
    );
    assert!(!s.completed);
    assert!(s.rejected_steps > 0);
    assert!(s.first_rejected_step_s.is_some());
    assert!(!s.first_rejection_reason.as_deref().unwrap().is_empty());
}

#[test]
fn an_interrupted_run_stops_at_the_tick_and_is_not_complete() {
    let s = run(short(&[]), Some(100));
    assert!(s.interrupted && !s.completed);
    assert_eq!((s.ticks, s.ticks_planned), (100, 3000));
    assert_eq!(s.rejected_steps, 0);
}
