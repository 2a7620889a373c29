//! The experiment's closed loop: discretization convergence, and a 7-DOF arm with a 3-D task.

use nalgebra::Vector3;
use telesync_core::control::{ControlInput, Controller, MasterTarget, ObstacleObservation};
use telesync_core::{Kinematics, PantographMaster};
use telesync_sim::sensors::TruePositionCamera;
use telesync_sim::{Experiment, Plant, Scenario};

/// (t, tool x, tool y, τ_O) at every 2 ms over the first 30 s of the default experiment.
fn first_30_s(period: f64, substeps: usize) -> Vec<[f64; 6]> {
    let mut setup = Scenario::paper().build().unwrap();
    setup.duration = 30.0;
    setup.params.period = period;
    setup.substeps = substeps;
    // The discretization of the controller and the plant is what is compared here, not the
    // limit guard's speed envelope: the paper's start spins joint 3 past the model's 10 rad/s in
    // its first 30 ms, and the envelope, which brakes one control period ahead, would brake that
    // transient at different instants at the two periods. The guard's own tests are in
    // tests/safety.rs.
    let mut safety = setup.safety_params();
    safety.limit_guard.speed_limit.fill(f64::INFINITY);
    setup.safety = Some(safety);
    let every = (0.002 / period).round() as usize;
    let mut samples = Vec::new();
    let mut tick = 0;
    Experiment::new(setup)
        .run(
            true,
            &mut TruePositionCamera::new(0.0, 1),
            &mut |r| {
                if tick % every == 0 {
                    samples.push([
                        r.t, r.tool[0], r.tool[1], r.tau_o[0], r.tau_o[1], r.tau_o[2],
                    ]);
                }
                tick += 1;
                Ok(())
            },
            &mut |_| {},
        )
        .unwrap();
    samples
}

#[test]
fn the_discretization_converges_from_2_ms_to_a_fifth_of_a_millisecond() {
    // The shipped discretization: 2 ms control period, two RK4 substeps (scenarios/paper.toml).
    let shipped = Scenario::paper().build().unwrap();
    assert_eq!((shipped.params.period, shipped.substeps), (0.002, 2));
    let coarse = first_30_s(0.002, 2);
    let fine = first_30_s(0.0002, 1);
    assert_eq!(coarse.len(), fine.len());
    for column in 1..6 {
        let values = fine.iter().map(|s| s[column]);
        let range =
            values.clone().fold(f64::NEG_INFINITY, f64::max) - values.fold(f64::INFINITY, f64::min);
        let worst = coarse
            .iter()
            .zip(&fine)
            .map(|(a, b)| (a[column] - b[column]).abs())
            .fold(0.0, f64::max);
        // Skip the first 0.1 s, where the initial transient saturates the torques.
        let settled = coarse
            .iter()
            .zip(&fine)
            .filter(|(a, _)| a[0] > 0.1)
            .map(|(a, b)| (a[column] - b[column]).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "column {column}: 2 ms vs 0.2 ms differ by {:.3} % of the range",
            100.0 * settled / range
        );
        assert!(range > 0.0);
        // docs/decisions.md's claim: within 0.3 % of each range.
        assert!(
            settled < 0.003 * range,
            "column {column}: differs by {settled} of a range {range} (worst {worst})"
        );
    }
}

#[test]
fn a_seven_joint_arm_tracks_a_3d_target_and_keeps_its_sensitivities_bounded() {
    let arm = telesync_sim::robots::arm7();
    let n = arm.dof();
    let ready = telesync_sim::robots::ARM7_READY;
    // A target 5 cm from the ready pose's flange.
    let start = arm.tool_position(&ready);
    let master = PantographMaster::default();
    let master_q = [0.0, std::f64::consts::FRAC_PI_2, 0.0];
    let m = master.tool_position(&master_q) * 0.75;
    let offset = [
        start.x - m.x + 0.03,
        start.y - m.y - 0.03,
        start.z - m.z + 0.03,
    ];
    let params = telesync_sim::robots::spatial_params(&arm, offset);
    assert_eq!(params.gamma.len(), n);
    let mut master = MasterTarget::new(Box::new(master), &params);
    let mut controller = Controller::new(arm.clone(), params).unwrap();
    let mut plant = Plant::new(arm, &ready);
    let obstacle = [ObstacleObservation {
        position: Vector3::new(start.x - 0.05, start.y + 0.1, start.z - 0.2),
        radius: 0.03,
        stamp: 0.0,
    }];
    let mut last_error = f64::NAN;
    let mut max_sensitivity: f64 = 0.0;
    for k in 0..2500 {
        let q = plant.q.clone();
        let v = plant.v.clone();
        let time = k as f64 * 0.002;
        let input = ControlInput {
            time,
            q: q.as_slice(),
            v: v.as_slice(),
            target: master.target(time, &master_q).unwrap(),
            obstacles: &obstacle,
        };
        let report = controller.step(&input).unwrap();
        assert!(report.tau.iter().all(|t| t.is_finite()));
        last_error = report.error_norm;
        max_sensitivity = max_sensitivity.max(report.max_abs_sensitivity);
        let tau: Vec<f64> = report.tau.iter().copied().collect();
        plant.advance(&tau, 0.002, 2).unwrap();
    }
    assert!(
        last_error < 2e-3,
        "the arm is {last_error} m from its target after 5 s"
    );
    assert!(
        max_sensitivity < 1e3 && max_sensitivity > 0.0,
        "max |S| = {max_sensitivity}"
    );
}
