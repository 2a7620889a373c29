//! The synchronization controller: its derivatives, its sensitivities and its closed-loop
//! behaviour on the paper's slave.

use std::f64::consts::FRAC_PI_2;

mod common;

use nalgebra::Vector3;
use telesync_core::control::analysis::{ClosedLoop, OperatingPoint, SensitivityIntegrator};
use telesync_core::control::objective::{joint_limit_barrier, objective_terms};
use telesync_core::control::{
    ControlInput, Controller, ControllerParams, MasterTarget, ObstacleDistance,
    ObstacleObservation, SensitivityScheme, StepError, TaskTarget,
};
use telesync_core::dynamics::forward_dynamics;
use telesync_core::integrate::{rk4_step, Rk4Stages};
use telesync_core::kinematics::forward_kinematics;
use telesync_core::robots::paper_slave;
use telesync_core::scalar::{derivative, seeded, Dual};
use telesync_core::{PantographMaster, RobotData, RobotModel};

const MASTER_START: [f64; 3] = [0.0, FRAC_PI_2, 0.0];
/// The slave's target for the master at `MASTER_START`: 0.75 · (0.26, −0.25) + (0.05, −0.1) m.
const STILL_TARGET: TaskTarget = TaskTarget {
    position: [0.245, -0.2875, 0.0],
    velocity: [0.0; 3],
};

/// A plant: the model integrated by RK4 with the torque held over `substeps` steps of a period.
struct Plant {
    model: RobotModel,
    data: RobotData<f64>,
    q: Vec<f64>,
    v: Vec<f64>,
}

impl Plant {
    fn new(model: RobotModel, q: Vec<f64>) -> Self {
        let n = model.dof();
        Self {
            data: RobotData::new(&model),
            model,
            q,
            v: vec![0.0; n],
        }
    }

    fn advance(&mut self, tau: &[f64], period: f64, substeps: usize) {
        let h = period / substeps as f64;
        let mut stages = Rk4Stages::new(self.q.len());
        let (model, data) = (&self.model, &mut self.data);
        for _ in 0..substeps {
            rk4_step(&mut self.q, &mut self.v, &mut stages, h, |q, v, qdd| {
                forward_dynamics(model, data, q, v, tau)?;
                qdd.copy_from_slice(data.qdd.as_slice());
                Ok::<(), telesync_core::ModelError>(())
            })
            .unwrap();
        }
    }
}

fn controller(optimal: bool) -> Controller {
    let mut params = ControllerParams::paper(3);
    params.optimal_term = optimal;
    Controller::new(paper_slave(), params).unwrap()
}

/// Runs controller and plant for `duration` s with a still master; returns the objective at
/// every tick.
fn run(
    ctrl: &mut Controller,
    plant: &mut Plant,
    t0: f64,
    duration: f64,
    obstacles: &[ObstacleObservation],
) -> Vec<f64> {
    let period = ctrl.params().period;
    let ticks = (duration / period).round() as usize;
    let mut objective = Vec::with_capacity(ticks);
    for k in 0..ticks {
        let input = ControlInput {
            time: t0 + k as f64 * period,
            q: &plant.q,
            v: &plant.v,
            target: STILL_TARGET,
            obstacles,
        };
        let report = ctrl.step(&input).unwrap();
        objective.push(report.objective);
        let tau = report.tau.as_slice().to_vec();
        plant.advance(&tau, period, 4);
    }
    objective
}

#[test]
fn sensitivities_match_finite_differences_of_the_closed_loop() {
    sensitivity_check(SensitivityScheme::ImplicitTrapezoid);
}

#[test]
fn implicit_explicit_sensitivities_match_finite_differences_too() {
    sensitivity_check(SensitivityScheme::ImplicitExplicit);
}

fn sensitivity_check(scheme: SensitivityScheme) {
    let xi0 = [0.3, -0.8, 1.2, 0.5, -0.2, 0.1, 0.01, -0.02];
    let (s, fd) =
        common::sensitivities_and_finite_differences(ControllerParams::paper(3), scheme, &xi0);
    let relative = (&fd - &s).norm() / fd.norm();
    eprintln!("{scheme:?} sensitivities vs closed-loop finite differences: relative error {relative:.2e}, |S| = {:.3}", fd.norm());
    assert!(
        fd.norm() > 1e-2,
        "the sensitivities are not trivial: |S| = {}",
        fd.norm()
    );
    assert!(
        relative < 1e-4,
        "relative error {relative:e}\nS = {s}\nFD = {fd}"
    );
}

#[test]
fn the_state_matrix_matches_finite_differences_of_the_closed_loop_rate() {
    for compensation in [false, true] {
        let mut params = ControllerParams::paper(3);
        params.gravity_compensation = compensation;
        let mut closed_loop = ClosedLoop::new(paper_slave(), params).unwrap();
        let (target, tv) = ([0.2, -0.3, 0.0], [0.01, -0.02, 0.0]);
        let xi = [0.4, -0.9, 1.0, 0.7, -0.3, 0.2, 0.01, -0.02];
        let p = [0.05, -0.03, 0.02];
        let task_target = TaskTarget {
            position: target,
            velocity: tv,
        };
        let point = OperatingPoint {
            target: &task_target,
            q: &xi[..3],
            v: &xi[3..6],
            error_integral: &xi[6..],
            tau_o: &p,
        };
        let a = closed_loop.linearize(&point).unwrap().state_matrix();
        let b = closed_loop.linearize(&point).unwrap().dqdd_dtau.clone();
        common::assert_linearization_matches_finite_differences(
            &mut closed_loop,
            (target, tv),
            &xi,
            p,
            (&a, &b),
            &format!("gravity compensation {compensation}"),
        );
    }
}

fn objective_gradient_check(
    params: &ControllerParams,
    q: [f64; 3],
    obstacles: &[ObstacleObservation],
) {
    let slave = paper_slave();
    let target = [0.2, -0.3, 0.0];
    let mut data = RobotData::<f64>::new(&slave);
    let mut dual = RobotData::<Dual<3>>::new(&slave);
    let qd: Vec<Dual<3>> = (0..3)
        .map(|i| {
            let mut e = [0.0; 3];
            e[i] = 1.0;
            seeded(q[i], e)
        })
        .collect();
    forward_kinematics(&slave, &mut dual, &qd);
    let ad = objective_terms(params, &dual, &qd, &target, obstacles).total();
    let mut value = |q: &[f64]| {
        forward_kinematics(&slave, &mut data, q);
        objective_terms(params, &data, q, &target, obstacles).total()
    };
    let h = 1e-7;
    for i in 0..3 {
        let (mut qp, mut qm) = (q, q);
        qp[i] += h;
        qm[i] -= h;
        let fd = (value(&qp) - value(&qm)) / (2.0 * h);
        let g = derivative(&ad, i);
        assert!(
            (fd - g).abs() < 1e-6 * (1.0 + g.abs()),
            "∂I_a/∂q{i}: AD {g} vs FD {fd} at {q:?}"
        );
    }
}

#[test]
fn the_objective_gradient_matches_finite_differences_near_an_obstacle_and_a_limit() {
    let obstacle = |x: f64, y: f64| ObstacleObservation {
        position: Vector3::new(x, y, 0.0),
        radius: 0.02,
        stamp: 0.0,
    };
    let q = [0.6, 0.9, 1.1];
    let slave = paper_slave();
    let mut data = RobotData::<f64>::new(&slave);
    forward_kinematics(&slave, &mut data, &q);
    let elbow = data.link_end[1];
    let mid = (data.link_start[1] + data.link_end[1]) * 0.5;
    for mode in [ObstacleDistance::LinkEnd, ObstacleDistance::ClosestPoint] {
        let mut params = ControllerParams::paper(3);
        params.obstacle_distance = mode;
        // Near an obstacle: 2 cm from link 2's end, and beside its middle.
        objective_gradient_check(&params, q, &[obstacle(elbow.x + 0.02, elbow.y)]);
        objective_gradient_check(
            &params,
            q,
            &[obstacle(mid.x + 0.01, mid.y - 0.015), obstacle(-0.2, -0.3)],
        );
        // Near a limit: inside the barrier, and on its continuation beyond the margin and q*.
        objective_gradient_check(&params, [2.55, -0.3, 0.2], &[]);
        objective_gradient_check(&params, [0.1, -2.61, 0.2], &[]);
        objective_gradient_check(&params, [0.1, 0.3, 2.7], &[obstacle(0.1, -0.2)]);
    }
}

#[test]
fn the_barrier_is_never_evaluated_outside_its_domain() {
    let (mu, q_star, margin) = (0.01, 2.618, 0.02);
    let b = |q: f64| joint_limit_barrier(q, mu, q_star, margin);
    let slope = |q: f64| {
        derivative(
            &joint_limit_barrier(seeded(q, [1.0]), mu, q_star, margin),
            0,
        )
    };
    // Inside: the paper's 2μq*/(q*² − q²).
    assert!((b(1.0) - 2.0 * mu * q_star / (q_star * q_star - 1.0)).abs() < 1e-15);
    // At and beyond q* it stays finite, positive, and keeps pushing the joint back inside.
    for q in [
        q_star - margin,
        q_star - 1e-9,
        q_star,
        q_star + 0.1,
        4.0,
        10.0,
    ] {
        for s in [1.0, -1.0] {
            let value = b(s * q);
            assert!(value.is_finite() && value > 0.0, "b({}) = {value}", s * q);
            assert!(
                slope(s * q) * s > 0.0,
                "the barrier's slope at {} points outward",
                s * q
            );
        }
    }
    // Continuous in value and slope across the margin.
    let u = q_star - margin;
    assert!((b(u - 1e-9) - b(u + 1e-9)).abs() < 1e-6);
    assert!((slope(u - 1e-9) - slope(u + 1e-9)).abs() < 1e-4 * slope(u));
}

#[test]
fn the_pid_alone_brings_the_slave_to_a_still_target() {
    let mut ctrl = controller(false);
    let mut plant = Plant::new(paper_slave(), vec![0.0; 3]);
    run(&mut ctrl, &mut plant, 0.0, 150.0, &[]);
    let report = ctrl
        .step(&ControlInput {
            time: 150.0,
            q: &plant.q,
            v: &plant.v,
            target: STILL_TARGET,
            obstacles: &[],
        })
        .unwrap();
    assert!((report.target[0] - 0.245).abs() < 1e-12 && (report.target[1] + 0.2875).abs() < 1e-12);
    eprintln!(
        "PID alone: {:.2e} m from the still target after 150 s",
        report.error_norm
    );
    assert!(
        report.error_norm < 1e-4,
        "final error {} m",
        report.error_norm
    );
}

#[test]
fn theorem_1_the_objective_never_rises_with_master_and_obstacle_still() {
    let mut ctrl = controller(false);
    let mut plant = Plant::new(paper_slave(), vec![0.0; 3]);
    // Settle under the PID with the obstacle in place, then let the optimal term act.
    let slave = paper_slave();
    let mut data = RobotData::<f64>::new(&slave);
    run(&mut ctrl, &mut plant, 0.0, 30.0, &[]);
    forward_kinematics(&slave, &mut data, &plant.q);
    let elbow = data.link_end[1];
    let obstacles = [ObstacleObservation {
        position: Vector3::new(elbow.x - 0.035, elbow.y, 0.0),
        radius: 0.02,
        stamp: 0.0,
    }];
    run(&mut ctrl, &mut plant, 30.0, 5.0, &obstacles);
    ctrl.set_optimal_term(true);
    let objective = run(&mut ctrl, &mut plant, 35.0, 20.0, &obstacles);
    let (first, last) = (objective[0], *objective.last().unwrap());
    // The largest rise of I_a above its lowest value so far.
    let mut lowest = f64::INFINITY;
    let mut worst_rise: f64 = 0.0;
    for &value in &objective {
        lowest = lowest.min(value);
        worst_rise = worst_rise.max(value - lowest);
    }
    eprintln!("Theorem 1: I_a {first:.5} → {last:.5}, largest rise above its running minimum {worst_rise:.2e}");
    assert!(
        worst_rise < 1e-6 * first,
        "I_a rose by {worst_rise} (from {first})"
    );
    assert!(
        first - last > 0.05 * first,
        "I_a went from {first} to {last}: not clearly lower"
    );
}

#[test]
fn non_finite_readings_never_reach_the_torque_output() {
    let mut ctrl = controller(true);
    let q = [0.1, 0.2, 0.3];
    let v = [0.0; 3];
    let ok = ControlInput {
        time: 0.0,
        q: &q,
        v: &v,
        target: STILL_TARGET,
        obstacles: &[],
    };
    ctrl.step(&ok).unwrap();
    let ticks = ctrl.state().ticks;
    let bad_q = [0.1, f64::NAN, 0.3];
    let error = ctrl
        .step(&ControlInput {
            q: &bad_q,
            time: 0.002,
            ..ok
        })
        .unwrap_err();
    assert!(
        matches!(
            error,
            StepError::NonFiniteInput {
                what: "slave q",
                index: 1,
                ..
            }
        ),
        "{error}"
    );
    let bad_target = TaskTarget::still([0.2, f64::INFINITY, 0.0]);
    assert!(matches!(
        ctrl.step(&ControlInput {
            target: bad_target,
            time: 0.002,
            ..ok
        }),
        Err(StepError::NonFiniteInput {
            what: "target position",
            index: 1,
            ..
        })
    ));
    let mut master = MasterTarget::new(
        Box::new(PantographMaster::default()),
        &ControllerParams::paper(3),
    );
    assert!(matches!(
        master.target(0.002, &[0.0, f64::INFINITY, 0.0]),
        Err(StepError::NonFiniteInput {
            what: "master q",
            index: 1,
            ..
        })
    ));
    assert_eq!(
        ctrl.state().ticks,
        ticks,
        "a rejected step leaves the state unchanged"
    );
    // A non-finite obstacle is dropped, counted, and the torque stays finite.
    let obstacles = [
        ObstacleObservation {
            position: Vector3::new(f64::NAN, 0.0, 0.0),
            radius: 0.02,
            stamp: 0.0,
        },
        ObstacleObservation {
            position: Vector3::new(0.1, -0.2, 0.0),
            radius: 0.02,
            stamp: 0.0,
        },
    ];
    let report = ctrl
        .step(&ControlInput {
            obstacles: &obstacles,
            time: 0.002,
            ..ok
        })
        .unwrap();
    assert_eq!((report.obstacles_used, report.obstacles_rejected), (1, 1));
    assert!(report.tau.iter().all(|t| t.is_finite()));
    // Torques respect the effort limits (10 N·m): the first step's PID force is ~300 N.
    let mut fresh = controller(false);
    let report = fresh.step(&ControlInput { q: &[0.0; 3], ..ok }).unwrap();
    assert!(report.saturated_joints > 0 && report.tau.iter().all(|t| t.abs() <= 10.0));
}

#[test]
fn the_sensitivity_step_stays_bounded_where_the_loop_is_stiffest() {
    // Without rotor inertia the fastest closed-loop mode is about 1100 rad/s: |λ| dt ≈ 2.2 at
    // 2 ms, where a plain explicit step diverges. Both schemes settle to the steady response.
    let mut bare = paper_slave();
    for joint in &mut bare.joints {
        joint.armature = 0.0;
    }
    let q = [0.3, 0.9, 1.1];
    let target = {
        let mut data = RobotData::<f64>::new(&bare);
        forward_kinematics(&bare, &mut data, &q);
        [data.tool_position.x, data.tool_position.y, 0.0]
    };
    for scheme in [
        SensitivityScheme::ImplicitTrapezoid,
        SensitivityScheme::ImplicitExplicit,
    ] {
        let mut closed_loop = ClosedLoop::new(bare.clone(), ControllerParams::paper(3)).unwrap();
        let mut s = SensitivityIntegrator::new(3, 2);
        let (v, q_i, tau_o) = ([0.0; 3], [0.0; 2], [0.0; 3]);
        let mut history = Vec::new();
        let task_target = TaskTarget::still(target);
        let point = OperatingPoint {
            target: &task_target,
            q: &q,
            v: &v,
            error_integral: &q_i,
            tau_o: &tau_o,
        };
        for _ in 0..5000 {
            match scheme {
                SensitivityScheme::ImplicitTrapezoid => {
                    let lin = closed_loop.linearize(&point).unwrap();
                    s.step_trapezoid(lin, 0.002).unwrap();
                }
                SensitivityScheme::ImplicitExplicit => {
                    let torque = closed_loop.evaluate_torque(&point);
                    let dynamics = closed_loop.dynamics(torque, &point).unwrap();
                    let rates = closed_loop.sensitivity_rates(dynamics, &point, &s.s, &[]);
                    s.step_implicit_explicit(&(&rates.stiff).into(), &rates.rate_v, 0.002)
                        .unwrap();
                }
            }
            history.push(s.max_abs());
        }
        assert!(
            history.iter().all(|x| x.is_finite() && *x < 1e3),
            "{scheme:?}: S grew to {:?}",
            history.last()
        );
        // Its slowest part still moves (the null space against gravity), but no oscillation grows.
        let late = &history[4000..];
        let spread = late.iter().cloned().fold(f64::MIN, f64::max)
            - late.iter().cloned().fold(f64::MAX, f64::min);
        assert!(
            spread < 0.5 * history[4999].max(1e-3),
            "{scheme:?}: S oscillates ({spread})"
        );
    }
}

#[test]
fn the_master_at_its_start_pose_gives_the_still_target() {
    let mut master = MasterTarget::new(
        Box::new(PantographMaster::default()),
        &ControllerParams::paper(3),
    );
    let first = master.target(0.0, &MASTER_START).unwrap();
    let second = master.target(0.002, &MASTER_START).unwrap();
    for k in 0..2 {
        assert!((first.position[k] - STILL_TARGET.position[k]).abs() < 1e-12);
        assert_eq!(second.velocity[k], 0.0, "a still master has no velocity");
    }
}

/// One tick of a master-driven loop: the master's reading is committed only if the controller
/// accepts the step.
fn master_tick(
    master: &mut MasterTarget,
    ctrl: &mut Controller,
    time: f64,
    master_q: &[f64],
    q: &[f64],
) -> Result<Vec<f64>, StepError> {
    let reading = master.propose(time, master_q)?;
    let report = ctrl.step(&ControlInput {
        time,
        q,
        v: &[0.0; 3],
        target: reading.target,
        obstacles: &[],
    })?;
    let tau = report.tau.as_slice().to_vec();
    master.commit(&reading);
    Ok(tau)
}

#[test]
fn a_step_the_controller_rejects_leaves_the_masters_velocity_estimate_unchanged() {
    let master = || {
        MasterTarget::new(
            Box::new(PantographMaster::default()),
            &ControllerParams::paper(3),
        )
    };
    let (mut tested, mut twin) = (master(), master());
    let (mut ctrl, mut ctrl_twin) = (controller(true), controller(true));
    let q = [0.1, 0.2, -0.1];
    // The master moves: q2 by 0.01 rad per 2 ms tick.
    let reading = |k: usize| [0.0, FRAC_PI_2 + 0.01 * k as f64, 0.0];
    for k in 0..3 {
        let t = 0.002 * k as f64;
        master_tick(&mut tested, &mut ctrl, t, &reading(k), &q).unwrap();
        master_tick(&mut twin, &mut ctrl_twin, t, &reading(k), &q).unwrap();
    }
    let (velocity, last) = (tested.velocity_estimate(), tested.last_reading());
    assert!(velocity.iter().any(|v| *v != 0.0), "the master moves");
    // The master's reading is good, the slave's is not: the controller rejects the step after
    // the master's target was computed.
    let rejected = master_tick(
        &mut tested,
        &mut ctrl,
        0.006,
        &reading(9),
        &[0.1, f64::NAN, 0.0],
    );
    assert!(matches!(rejected, Err(StepError::NonFiniteInput { .. })));
    assert_eq!(tested.velocity_estimate(), velocity);
    assert_eq!(tested.last_reading(), last);
    // The next tick's target velocity and torque are those of the twin that never saw it.
    let a = master_tick(&mut tested, &mut ctrl, 0.006, &reading(3), &q).unwrap();
    let b = master_tick(&mut twin, &mut ctrl_twin, 0.006, &reading(3), &q).unwrap();
    assert_eq!(a, b);
    assert_eq!(tested.velocity_estimate(), twin.velocity_estimate());
    assert_ne!(
        tested.velocity_estimate(),
        velocity,
        "an accepted step counts"
    );
    assert_eq!(tested.last_reading().map(|(t, _)| t), Some(0.006));
}

#[test]
fn every_integrator_advances_over_the_measured_interval() {
    let mut ctrl = controller(false);
    let (q, v) = ([0.1, 0.2, 0.3], [0.0; 3]);
    let at = |time| ControlInput {
        time,
        q: &q,
        v: &v,
        target: STILL_TARGET,
        obstacles: &[],
    };
    let first = ctrl.step(&at(0.0)).unwrap();
    assert_eq!(
        first.step_interval, 0.002,
        "the first tick takes the period"
    );
    let error = first.error;
    // A late tick (3 ms): q_I = ∫ e dt over the 3 ms actually elapsed, e constant.
    let late = ctrl.step(&at(0.003)).unwrap();
    assert_eq!(late.step_interval, 0.003);
    for k in 0..2 {
        let expected = 0.003 * error[k];
        let got = ctrl.state().error_integral[k];
        assert!(
            (got - expected).abs() < 1e-15,
            "q_I[{k}] = {got}, ∫e dt = {expected}"
        );
    }
    // Time that does not advance is refused, the state unchanged.
    let integral = ctrl.state().error_integral.clone();
    assert!(matches!(
        ctrl.step(&at(0.003)),
        Err(StepError::TimeNotIncreasing { .. })
    ));
    assert_eq!(ctrl.state().error_integral, integral);
    // A stall integrates over at most MAX_STEP_PERIODS periods.
    let stalled = ctrl.step(&at(1.0)).unwrap();
    let cap = telesync_core::control::MAX_STEP_PERIODS * 0.002;
    assert!((stalled.step_interval - cap).abs() < 1e-15);
}

#[test]
fn switching_the_optimal_term_off_zeroes_the_reported_gradient() {
    let mut ctrl = controller(true);
    let (q, v) = ([0.3, 0.4, 0.5], [0.0; 3]);
    let obstacles = [ObstacleObservation {
        position: Vector3::new(0.05, -0.2, 0.0),
        radius: 0.02,
        stamp: 0.0,
    }];
    let at = |time| ControlInput {
        time,
        q: &q,
        v: &v,
        target: STILL_TARGET,
        obstacles: &obstacles,
    };
    ctrl.step(&at(0.0)).unwrap();
    let on = ctrl.step(&at(0.002)).unwrap();
    assert!(
        on.gradient.iter().any(|g| *g != 0.0),
        "near an obstacle the gradient is not zero"
    );
    ctrl.set_optimal_term(false);
    let off = ctrl.step(&at(0.004)).unwrap();
    assert!(off.gradient.iter().all(|g| *g == 0.0), "{:?}", off.gradient);
    assert!(off.tau_o.iter().all(|t| *t == 0.0));
}
