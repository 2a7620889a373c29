//! The loop's timing faults: control-period jitter (each tick late by at most the jitter, the
//! same lateness for the same seed) and lost camera frames (at their probability).

use std::path::Path;

use nalgebra::Vector3;
use telesync_sim::methods::Method;
use telesync_sim::scenario::{Scenario, PAPER_SCENARIO};
use telesync_sim::sensors::{FrameSchedule, SceneView, TruePositionCamera};
use telesync_sim::Experiment;

/// Tick times of 2 s of the paper's experiment with the PID alone and a jitter `jitter` (s).
fn tick_times(jitter: f64) -> Vec<f64> {
    let mut setup = Scenario::paper().build().unwrap();
    setup.duration = 2.0;
    setup.period_jitter = jitter;
    let mut times = Vec::new();
    Experiment::new(setup)
        .run_method(
            Method::PidOnly,
            &mut TruePositionCamera::new(0.0, 1),
            &mut |r| {
                times.push(r.t);
                Ok(())
            },
            &mut |_| {},
        )
        .unwrap();
    times
}

#[test]
fn each_tick_runs_late_by_at_most_the_jitter_and_the_lateness_is_seeded() {
    let (period, jitter) = (0.002, 0.3e-3);
    let times = tick_times(jitter);
    assert_eq!(times.len(), 1000);
    let late: Vec<f64> = times
        .iter()
        .enumerate()
        .map(|(k, t)| t - k as f64 * period)
        .collect();
    let (low, high) = late
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    eprintln!("lateness {:.1}-{:.1} µs", 1e6 * low, 1e6 * high);
    assert!(
        low >= -1e-12 && high < jitter,
        "lateness outside [0, jitter)"
    );
    assert!(
        high - low > 0.9 * jitter,
        "the ticks are not spread over the jitter"
    );
    assert_eq!(times, tick_times(jitter), "the same seed, other tick times");
    let on_time = tick_times(0.0);
    assert!(on_time
        .iter()
        .enumerate()
        .all(|(k, &t)| t == k as f64 * period));
}

#[test]
fn frames_are_lost_at_their_probability_and_the_last_frame_is_kept() {
    let obstacles = [(Vector3::new(0.3, 0.1, 0.0), 0.02)];
    let mut camera = TruePositionCamera::new(0.0, 1);
    for p in [0.0, 0.3] {
        let mut schedule = FrameSchedule::new(10.0, 0.0).with_drops(p, 7);
        let frames = 2000;
        for k in 0..frames {
            let scene = SceneView {
                time: k as f64 * 0.1,
                obstacles: &obstacles,
                links: &[],
                link_radius: 0.01,
            };
            schedule.capture(&mut camera, &scene).unwrap();
            schedule.deliver(scene.time);
            if k > 20 {
                assert_eq!(schedule.held.len(), 1, "a frame lost empties what is held");
            }
        }
        let rate = schedule.dropped as f64 / frames as f64;
        // σ of the rate: √(p(1 − p)/2000) ≈ 0.01 at p = 0.3; four σ either side.
        eprintln!("p = {p}: {} of {frames} frames lost", schedule.dropped);
        assert!(
            (rate - p).abs() <= 0.041,
            "lost {rate:.3} of the frames, p = {p}"
        );
    }
}

#[test]
fn a_loss_probability_of_one_or_more_is_refused_with_its_key() {
    let text = PAPER_SCENARIO.replacen("[camera]\n", "[camera]\ndrop_probability = 1.0\n", 1);
    let err = Scenario::parse(&text, Path::new("drops.toml"))
        .unwrap()
        .build()
        .unwrap_err()
        .to_string();
    assert!(err.contains("camera.drop_probability"), "{err}");
    let text = PAPER_SCENARIO.replacen(
        "[controller]\n",
        "[controller]\nperiod_jitter_s = 0.0015\n",
        1,
    );
    let err = Scenario::parse(&text, Path::new("jitter.toml"))
        .unwrap()
        .build()
        .unwrap_err()
        .to_string();
    assert!(err.contains("controller.period_jitter_s"), "{err}");
}
