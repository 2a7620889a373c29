//! The slave keeps itself safe away from the paper's scenario: τ_O stays in its box, no joint
//! reaches its limit, and the optimal term does not run away, in closed loop with the plant.

use std::path::Path;

use telesync_core::control::{
    ControlInput, Controller, ControllerParams, MasterTarget, SafetyParams, StepStatus, TaskTarget,
};
use telesync_core::robots::paper_slave;
use telesync_core::RobotModel;
use telesync_sim::robots::{arm7, ARM7_READY};
use telesync_sim::scenario::{ExperimentSetup, PAPER_SCENARIO};
use telesync_sim::sensors::TruePositionCamera;
use telesync_sim::{Experiment, Plant, RunSummary, Scenario};

/// What a whole run did, tick by tick, beside its summary.
struct Watched {
    summary: RunSummary,
    /// Largest |q_i − c_i| / q*_i over the run.
    worst_limit_ratio: f64,
    /// Largest |τ_i| / effort_i over the run.
    worst_effort_ratio: f64,
    /// Largest |τ_O,i| / τ_O,max,i over the run.
    worst_tau_o_ratio: f64,
}

fn watch(setup: &ExperimentSetup, optimal: bool) -> Watched {
    let safety = SafetyParams::for_model(&setup.slave, &setup.params);
    let efforts: Vec<f64> = setup.slave.effort_limits().collect();
    let (center, limit) = (&setup.params.joint_center, &setup.params.joint_limit);
    let (mut limits, mut effort, mut tau_o) = (0.0_f64, 0.0_f64, 0.0_f64);
    let summary = Experiment::new(setup.clone())
        .run(
            optimal,
            &mut TruePositionCamera::new(0.0, 1),
            &mut |r| {
                for i in 0..r.q.len() {
                    limits = limits.max((r.q[i] - center[i]).abs() / limit[i]);
                    effort = effort.max(r.tau[i].abs() / efforts[i]);
                    tau_o = tau_o.max(r.tau_o[i].abs() / safety.tau_o_limit[i]);
                }
                Ok(())
            },
            &mut |_| {},
        )
        .unwrap();
    Watched {
        summary,
        worst_limit_ratio: limits,
        worst_effort_ratio: effort,
        worst_tau_o_ratio: tau_o,
    }
}

/// Both runs of `setup` keep every joint inside its limits, every torque within its effort and
/// τ_O in its box, with no rejected step.
fn assert_safe(name: &str, setup: &ExperimentSetup) -> [Watched; 2] {
    [true, false].map(|optimal| {
        let w = watch(setup, optimal);
        let s = &w.summary;
        eprintln!(
            "{name}, optimal term {optimal}: max |q − c|/q* {:.4}, max |τ|/effort {:.3}, \
             max |τ_O|/τ_O,max {:.3} (|τ_O| {:.3} N·m), max error after the transient {:.2} mm, \
             guard on {} ticks, τ_O at its bound {} ticks, {} resets",
            w.worst_limit_ratio,
            w.worst_effort_ratio,
            w.worst_tau_o_ratio,
            s.max_abs_tau_o_nm,
            1e3 * s.max_error_m_after_transient,
            s.limit_guard_ticks,
            s.tau_o_at_bound_ticks,
            s.optimal_term_resets,
        );
        assert!(
            w.worst_limit_ratio < 1.0 && s.joint_limits_respected,
            "{name}: a joint reached {:.4} of its limit",
            w.worst_limit_ratio
        );
        assert!(
            w.worst_effort_ratio <= 1.0,
            "{name}: torque beyond the effort"
        );
        assert!(w.worst_tau_o_ratio <= 1.0, "{name}: τ_O left its box");
        assert_eq!(s.rejected_steps, 0, "{name}: steps were rejected");
        w
    })
}

fn paper_from(initial_q: [f64; 3]) -> ExperimentSetup {
    let mut setup = Scenario::paper().build().unwrap();
    setup.slave_q0 = initial_q.to_vec();
    setup
}

#[test]
fn the_paper_slave_started_near_its_limit_stays_inside_and_the_optimal_term_stays_bounded() {
    // Both starts made the optimal run diverge to |q| ≈ 11 000 rad, |τ_O| ≈ 1e5 N·m, and carried
    // joint 1 through its limit in the τ_O = 0 run.
    for q1 in [2.5, 2.6] {
        let [optimal, _] =
            assert_safe(&format!("q(0) = [{q1}, 0, 0]"), &paper_from([q1, 0.0, 0.0]));
        assert!(optimal.summary.max_abs_tau_o_nm.is_finite());
    }
}

#[test]
fn the_paper_slave_started_on_its_limit_is_brought_inside_and_kept_there() {
    // On the limit itself: not strictly inside, so the guard's promise is that the joint goes
    // no further out and comes back inside.
    let setup = paper_from([2.618, 0.0, 0.0]);
    for optimal in [true, false] {
        let w = watch(&setup, optimal);
        eprintln!(
            "q(0) on the limit, optimal {optimal}: max |q|/q* {:.5}, final-run max |q| {:?}",
            w.worst_limit_ratio, w.summary.max_abs_q_rad
        );
        assert!(w.worst_limit_ratio <= 1.0 + 1e-9, "went beyond the limit");
        assert!(w.worst_effort_ratio <= 1.0 && w.worst_tau_o_ratio <= 1.0);
        assert_eq!(w.summary.rejected_steps, 0);
    }
}

/// Null-space damping K_N for arm7 on the x-y task (N·m·s/rad): inside the window where both
/// limit settings track (1 to 3 here), and below the sampled-data bound 2 λ_min(M) / T ≈ 4.7 of
/// the Panda's flange joint (λ_min ≈ 0.0047 kg·m² at the ready pose, T = 2 ms; at K_N = 5 the
/// held damping torque overshoots and the guard acts on most ticks).
const ARM7_NULL_SPACE_DAMPING: f64 = 2.0;

/// The arm7 scenario of the report: the paper's gains on the task axes x, y, gravity
/// compensation, the Panda's ready pose, and the arm's own (asymmetric) limits or the paper's
/// ±2.618 rad; the null space damped by `null_space_damping`.
fn arm7_setup_damped(urdf_limits: bool, null_space_damping: f64) -> ExperimentSetup {
    let mut setup = Scenario::paper().build().unwrap();
    let arm = arm7();
    let n = arm.dof();
    let mut params = ControllerParams {
        gravity_compensation: true,
        null_space_damping,
        ..ControllerParams::paper(n)
    };
    if urdf_limits {
        params.joint_limit = arm
            .joints
            .iter()
            .map(|j| 0.5 * (j.limits.upper - j.limits.lower))
            .collect();
        params.joint_center = arm
            .joints
            .iter()
            .map(|j| 0.5 * (j.limits.upper + j.limits.lower))
            .collect();
    }
    setup.params = params;
    setup.slave = arm;
    setup.slave_q0 = ARM7_READY.to_vec();
    setup
}

fn arm7_setup(urdf_limits: bool) -> ExperimentSetup {
    arm7_setup_damped(urdf_limits, ARM7_NULL_SPACE_DAMPING)
}

fn arm7_name(urdf_limits: bool) -> &'static str {
    if urdf_limits {
        "arm7, URDF limits"
    } else {
        "arm7, ±2.618 rad"
    }
}

#[test]
fn arm7_on_the_papers_task_keeps_its_limits_and_tracks_with_the_optimal_term_on() {
    // Undamped, the optimal run diverged to |q| ≈ 16 000 rad and |τ_O| ≈ 3e5 N·m before the
    // guard and the monitor; with them, and without the null-space damping the optimal runs ended 1163 mm (URDF limits, 10 resets of
    // the optimal term) and 84 mm (±2.618 rad, 6 resets) from the target, against 4.5 and
    // 1.2 mm for τ_O = 0: τ_O drove the five-dimensional null space, held by nothing but
    // 0.1 N·m·s/rad of joint friction, into the limit guard.
    for urdf_limits in [true, false] {
        let name = arm7_name(urdf_limits);
        let [optimal, pid] = assert_safe(name, &arm7_setup(urdf_limits));
        let (e_opt, e_pid) = (
            optimal.summary.max_error_m_after_transient,
            pid.summary.max_error_m_after_transient,
        );
        assert!(
            e_opt <= 3.0 * e_pid + 2e-3,
            "{name}: the optimal run's error {e_opt} m against the PID's {e_pid} m"
        );
        assert_eq!(
            optimal.summary.optimal_term_resets, 0,
            "{name}: the monitor had to reset the optimal term"
        );
        assert!(
            optimal.summary.max_abs_tau_o_nm > 0.0,
            "{name}: the optimal term never acted"
        );
    }
}

#[test]
fn arm7_without_null_space_damping_is_caught_by_the_monitor() {
    // The undamped law still runs safely: what it cannot do is track; the monitor says so.
    for urdf_limits in [true, false] {
        let name = arm7_name(urdf_limits);
        let [optimal, pid] = assert_safe(name, &arm7_setup_damped(urdf_limits, 0.0));
        let (e_opt, e_pid) = (
            optimal.summary.max_error_m_after_transient,
            pid.summary.max_error_m_after_transient,
        );
        assert!(
            e_opt < 3.0 * e_pid + 2e-3 || optimal.summary.optimal_term_resets > 0,
            "{name}: optimal run's error {e_opt} m against the PID's {e_pid} m, no reset reported"
        );
    }
}

#[test]
fn the_null_space_damping_comes_from_the_scenario_and_is_bounded() {
    let with = |value: &str| {
        let line = format!("[controller]\nnull_space_damping = {value}\n");
        let text = PAPER_SCENARIO.replacen("[controller]\n", &line, 1);
        Scenario::parse(&text, Path::new("damped.toml"))
            .unwrap()
            .build()
    };
    assert_eq!(
        Scenario::paper().build().unwrap().params.null_space_damping,
        0.0
    );
    assert_eq!(with("2.5").unwrap().params.null_space_damping, 2.5);
    for bad in ["-1.0", "1e5", "nan", "inf"] {
        let err = with(bad).unwrap_err().to_string();
        assert!(
            err.contains("controller.null_space_damping") && err.contains("10000"),
            "{bad}: {err}"
        );
    }
}

/// A seeded generator (SplitMix64), uniform in [0, 1).
struct Uniform(u64);

impl Uniform {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn between(&mut self, low: f64, high: f64) -> f64 {
        low + (high - low) * self.next()
    }
}

/// Closed loop of `slave` under `params` from (`q0`, `v0`) towards a still `target` for
/// `duration` s; returns (largest |q_i − c_i| / q*_i, largest |τ_i| / effort_i, ticks guarded,
/// ticks where the guard's brake did not fit the effort limits).
fn closed_loop(
    slave: &RobotModel,
    params: &ControllerParams,
    q0: &[f64],
    v0: &[f64],
    target: [f64; 3],
    duration: f64,
) -> (f64, f64, usize, usize) {
    let mut controller = Controller::new(slave.clone(), params.clone()).unwrap();
    let mut plant = Plant::new(slave.clone(), q0);
    plant.v.copy_from_slice(v0);
    let efforts: Vec<f64> = slave.effort_limits().collect();
    let ticks = (duration / params.period).round() as usize;
    let (mut limits, mut effort, mut guarded, mut saturated) = (0.0_f64, 0.0_f64, 0, 0);
    let mut tau = vec![0.0; slave.dof()];
    for k in 0..ticks {
        for i in 0..slave.dof() {
            let x = (plant.q[i] - params.joint_center[i]).abs() / params.joint_limit[i];
            limits = limits.max(x);
        }
        let q = plant.q.clone();
        let v = plant.v.clone();
        let report = controller
            .step(&ControlInput {
                time: k as f64 * params.period,
                q: q.as_slice(),
                v: v.as_slice(),
                target: TaskTarget::still(target),
                obstacles: &[],
            })
            .unwrap();
        if report.status != StepStatus::Normal {
            guarded += (report.guarded_joints > 0) as usize;
        }
        saturated += report.guard_saturated as usize;
        for i in 0..slave.dof() {
            tau[i] = report.tau[i];
            effort = effort.max(tau[i].abs() / efforts[i]);
        }
        plant.advance(&tau, params.period, 2).unwrap();
    }
    (limits, effort, guarded, saturated)
}

/// From random starts strictly inside the guard's envelope (positions up to 98 % of q*_i − δ
/// from each centre, velocities up to 90 % of what the joint can still brake from there at
/// a_i, and of its speed limit v̄_i: the guard's domain), the PID and the optimal term pull the
/// tool towards random targets, many beyond what the limits allow; no joint may ever reach its
/// limit, not even on ticks where the guard reports that its brake did not fit the effort
/// limits at once (those are counted and printed).
fn limits_hold_from_random_starts(
    name: &str,
    slave: &RobotModel,
    params: &ControllerParams,
    reach: f64,
    trials: usize,
    seed: u64,
) {
    let mut random = Uniform(seed);
    let guard = SafetyParams::for_model(slave, params).limit_guard;
    let margin = guard.margin;
    let (mut worst, mut guarded_runs, mut saturated_runs) = (0.0_f64, 0, 0);
    for trial in 0..trials {
        let q0: Vec<f64> = (0..slave.dof())
            .map(|i| {
                let inner = params.joint_limit[i] - margin;
                params.joint_center[i] + inner * random.between(-0.98, 0.98)
            })
            .collect();
        let v0: Vec<f64> = (0..slave.dof())
            .map(|i| {
                let towards = random.between(-1.0, 1.0);
                let x = q0[i] - params.joint_center[i];
                let left = params.joint_limit[i] - margin - x * towards.signum();
                let brakeable = (2.0 * guard.deceleration[i] * left).sqrt();
                0.9 * towards * brakeable.min(guard.speed_limit[i])
            })
            .collect();
        let target = [
            random.between(-reach, reach),
            random.between(-reach, reach),
            random.between(-reach, reach),
        ];
        let mut params = params.clone();
        params.optimal_term = trial % 2 == 0;
        let (limits, effort, guarded, saturated) =
            closed_loop(slave, &params, &q0, &v0, target, 1.5);
        assert!(
            limits < 1.0,
            "{name}, trial {trial}: a joint reached {limits:.4} of its limit from {q0:?}, \
             {v0:?} towards {target:?} (the brake did not fit on {saturated} ticks)"
        );
        worst = worst.max(limits);
        saturated_runs += (saturated > 0) as usize;
        assert!(
            effort <= 1.0,
            "{name}, trial {trial}: torque beyond the effort"
        );
        guarded_runs += (guarded > 0) as usize;
    }
    eprintln!(
        "{name}: {trials} random starts, the guard acted in {guarded_runs}, its brake did not \
         fit at once in {saturated_runs}; the joints came within {worst:.4} of their limits"
    );
    assert!(
        guarded_runs > 0,
        "{name}: no trial came near a limit: the test tests nothing"
    );
}

#[test]
fn no_joint_of_the_paper_slave_ever_reaches_its_limit_from_random_starts() {
    let slave = paper_slave();
    limits_hold_from_random_starts(
        "paper slave",
        &slave,
        &ControllerParams::paper(3),
        0.6,
        60,
        7,
    );
}

#[test]
fn no_joint_of_arm7_ever_reaches_its_asymmetric_urdf_limits_from_random_starts() {
    let setup = arm7_setup(true);
    let mut params = setup.params.clone();
    params.task_axes = vec![0, 1, 2];
    params.kp = vec![1000.0; 3];
    params.kd = vec![70.0; 3];
    params.ki = vec![50.0; 3];
    params.master_offset = vec![0.0; 3];
    assert!(
        params.joint_center.iter().any(|c| c.abs() > 0.1),
        "the limits are asymmetric"
    );
    // A Panda whipped by a saturated Cartesian PID towards targets out of reach: 5 of these 16
    // starts (from rest) carried a joint up to 1.36 q* when the guard ignored the speed limits
    // and the acceleration the command gives within one period.
    limits_hold_from_random_starts("arm7", &setup.slave, &params, 1.2, 32, 11);
}

#[test]
fn the_guard_is_silent_inside_its_envelope_and_brakes_on_it() {
    // The seam the experiment uses: the master's target through the guarded controller.
    let setup = paper_from([2.5, 0.0, 0.0]);
    let mut master = MasterTarget::new(Box::new(setup.master), &setup.params);
    let target = master.target(0.0, &setup.master_start()).unwrap();
    let step = |v1: f64| {
        let mut controller = Controller::new(setup.slave.clone(), setup.params.clone()).unwrap();
        let report = controller
            .step(&ControlInput {
                time: 0.0,
                q: &setup.slave_q0,
                v: &[v1, 0.0, 0.0],
                target,
                obstacles: &[],
            })
            .unwrap();
        (report.guarded_joints, report.tau[0], report.status)
    };
    // 2.5 rad at rest is 0.068 rad inside the inner line (2.568 rad): the joint can stop.
    let (guarded, _, status) = step(0.0);
    assert_eq!((guarded, status), (0, StepStatus::Normal));
    // At 5 rad/s outwards it cannot stop in 0.068 rad at a ≈ 50 rad/s²: full brake, inwards.
    let (guarded, tau, status) = step(5.0);
    assert_eq!((guarded, status), (1, StepStatus::LimitGuardActive));
    assert!(tau < -5.0, "τ₁ = {tau} N·m does not brake");
}
