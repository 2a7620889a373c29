//! Every method on the default scenario (the paper's experiment, the true-position camera).

use telesync_sim::methods::Method;
use telesync_sim::sensors::TruePositionCamera;
use telesync_sim::{Experiment, Scenario};

#[test]
fn every_method_runs_the_default_scenario() {
    let experiment = Experiment::new(Scenario::paper().build().unwrap());
    let effort = experiment
        .setup
        .slave
        .effort_limits()
        .fold(f64::INFINITY, f64::min);
    for method in Method::available_all() {
        let mut camera = TruePositionCamera::new(0.0, 2);
        let s = experiment
            .run_method(method, &mut camera, &mut |_| Ok(()), &mut |_| {})
            .unwrap();
        let clearance = s
            .min_clearance_m
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        println!(
            "| {method} | {:.2} | {:.2} | {:+.1} | {} | {} | {:.2} | {:.1} | {} |",
            1e3 * s.max_error_m_after_transient,
            1e3 * s.rms_error_m_after_transient,
            1e3 * clearance,
            if s.collided {
                format!("links {:?}", s.collision_links)
            } else {
                "none".into()
            },
            s.joint_limits_respected,
            s.max_abs_tau_nm,
            s.controller_step_ns.p50 / 1e3,
            s.constraints_relaxed_ticks,
        );
        assert_eq!(s.rejected_steps, 0, "{method}");
        assert!(s.max_abs_tau_nm <= effort + 1e-12, "{method}");
        assert!(s.joint_limits_respected, "{method}");
        match method {
            // The paper's claims: the optimal term avoids the obstacle, the PID alone hits link 2.
            Method::Paper => assert!(!s.collided && s.max_error_m_after_transient < 0.01),
            Method::PidOnly => assert!(s.collision_links.contains(&2)),
            // Both baselines keep the arm off the obstacle of this scenario.
            Method::PotentialField | Method::Cbf => assert!(!s.collided, "{method}"),
            Method::ClosestPoint => {}
        }
    }
}
