//! What keeps the controller's output safe whatever it reads: the box on τ_O, the divergence
//! monitor, the state left as it was after a failed step, and a fuzz of the step with finite,
//! huge, NaN and infinite readings.

use nalgebra::Vector3;
use telesync_core::control::{
    ControlInput, Controller, ControllerParams, ObstacleObservation, ResetReason, SafetyParams,
    StepError, StepStatus, TaskTarget,
};
use telesync_core::robots::{paper_slave, uniform_chain};
use telesync_core::RobotModel;

/// The slave's target for the paper's master at rest (m).
const TARGET: TaskTarget = TaskTarget {
    position: [0.245, -0.2875, 0.0],
    velocity: [0.0; 3],
};

/// An obstacle 3 cm beside link 2's end at q = (0.3, 0.6, 0.9): the optimal term acts at once.
fn obstacle() -> ObstacleObservation {
    let slave = paper_slave();
    let mut data = telesync_core::RobotData::<f64>::new(&slave);
    telesync_core::kinematics::forward_kinematics(&slave, &mut data, &[0.3, 0.6, 0.9]);
    let elbow = data.link_end[1];
    ObstacleObservation {
        position: Vector3::new(elbow.x + 0.03, elbow.y, 0.0),
        radius: 0.02,
        stamp: 0.0,
    }
}

fn input<'a>(
    time: f64,
    q: &'a [f64],
    v: &'a [f64],
    obstacles: &'a [ObstacleObservation],
) -> ControlInput<'a> {
    ControlInput {
        time,
        q,
        v,
        target: TARGET,
        obstacles,
    }
}

fn controller_with(safety: impl FnOnce(&mut SafetyParams), params: ControllerParams) -> Controller {
    let slave = paper_slave();
    let mut s = SafetyParams::for_model(&slave, &params);
    safety(&mut s);
    Controller::with_safety(slave, params, s).unwrap()
}

#[test]
fn the_gradient_flow_is_projected_onto_the_box_of_tau_o() {
    let params = ControllerParams {
        gamma: vec![1e4; 3],
        ..ControllerParams::paper(3)
    };
    let bound = 1e-3;
    // The monitor off: this is the box alone (held at its bound, the monitor would reset τ_O).
    let mut ctrl = controller_with(
        |s| {
            s.tau_o_limit = vec![bound; 3];
            s.monitor.enabled = false;
        },
        params,
    );
    let (q, v, obstacles) = ([0.3, 0.6, 0.9], [0.0; 3], [obstacle()]);
    let mut pinned = 0;
    for k in 0..200 {
        let report = ctrl
            .step(&input(k as f64 * 0.002, &q, &v, &obstacles))
            .unwrap();
        assert!(report.tau_o.iter().all(|t| t.abs() <= bound));
        pinned += (report.tau_o_at_bound > 0) as usize;
        assert!(ctrl.state().tau_o.iter().all(|t| t.abs() <= bound));
    }
    eprintln!("τ_O held at its bound of {bound} N·m on {pinned} of 200 ticks");
    assert!(
        pinned > 0,
        "Γ = 1e4 near an obstacle never reached the bound"
    );
    assert!(
        ctrl.state().tau_o.iter().any(|t| t.abs() == bound),
        "the flow should sit on the box"
    );
}

#[test]
fn the_monitor_resets_an_optimal_term_whose_sensitivities_stay_clamped() {
    // A sensitivity limit so low that S is scaled back on every tick. The limit guard off: on
    // this held state its look-ahead brakes the light distal joint (a full-effort torque would
    // carry it past its speed limit within one period), and its status would hide the hold's.
    let params = ControllerParams {
        sensitivity_limit: 1e-9,
        ..ControllerParams::paper(3)
    };
    let mut ctrl = controller_with(|s| s.limit_guard.enabled = false, params);
    let clamped_time = ctrl.safety().monitor.clamped_time;
    let (q, v, obstacles) = ([0.3, 0.6, 0.9], [0.0; 3], [obstacle()]);
    let mut first_reset = None;
    for k in 0..100 {
        let report = ctrl
            .step(&input(k as f64 * 0.002, &q, &v, &obstacles))
            .unwrap();
        if let StepStatus::OptimalTermReset(reason) = report.status {
            assert_eq!(reason, ResetReason::SensitivityClamped);
            assert_eq!(report.optimal_term_resets, 1);
            first_reset = Some(k);
            break;
        }
        assert!(report.sensitivity_clamped);
    }
    let k = first_reset.expect("S clamped for 0.2 s and no reset");
    eprintln!("reset after {k} clamped ticks ({clamped_time} s at 2 ms)");
    assert_eq!(k + 1, (clamped_time / 0.002).round() as usize);
    assert!(ctrl.state().tau_o.iter().all(|t| *t == 0.0));
    assert!(ctrl.sensitivities().iter().all(|s| *s == 0.0));
    // The run goes on under the PID, the optimal term held off, then afresh.
    let holdoff = ctrl.safety().monitor.holdoff;
    let mut t = 0.002 * (k + 1) as f64;
    while t < 0.002 * (k + 1) as f64 + holdoff - 1e-9 {
        let report = ctrl.step(&input(t, &q, &v, &obstacles)).unwrap();
        assert_eq!(report.status, StepStatus::OptimalTermHeld);
        assert!(
            ctrl.sensitivities().iter().all(|s| *s == 0.0),
            "held off at {t} s"
        );
        t += 0.002;
    }
    // (The hold's last tick may fall one rounding either side of its end.)
    let mut last = StepStatus::OptimalTermHeld;
    for tick in 0..2 {
        last = ctrl
            .step(&input(t + 0.002 * tick as f64, &q, &v, &obstacles))
            .unwrap()
            .status;
    }
    assert_eq!(last, StepStatus::Normal);
    assert!(
        ctrl.sensitivities().iter().any(|s| *s != 0.0),
        "not resumed after the hold"
    );
}

#[test]
fn a_non_finite_sensitivity_resets_the_optimal_term_instead_of_poisoning_it() {
    // v = 1e200 is finite but its velocity terms overflow: S would come out non-finite. With the
    // guard off, the torque itself stays finite (cut to the effort limits).
    let mut ctrl = controller_with(
        |s| s.limit_guard.enabled = false,
        ControllerParams::paper(3),
    );
    let (q, obstacles) = ([0.3, 0.6, 0.9], [obstacle()]);
    for k in 0..20 {
        ctrl.step(&input(k as f64 * 0.002, &q, &[0.0; 3], &obstacles))
            .unwrap();
    }
    let report = ctrl
        .step(&input(0.04, &q, &[1e200, 0.0, 0.0], &obstacles))
        .unwrap();
    assert_eq!(
        report.status,
        StepStatus::OptimalTermReset(ResetReason::NonFinite)
    );
    assert!(report.tau.iter().all(|t| t.is_finite() && t.abs() <= 10.0));
    assert!(ctrl.sensitivities().iter().all(|s| *s == 0.0));
    assert!(ctrl.state().tau_o.iter().all(|t| *t == 0.0));
    let report = ctrl.step(&input(0.042, &q, &[0.0; 3], &obstacles)).unwrap();
    assert!(report.tau.iter().all(|t| t.is_finite()));
}

#[test]
fn a_step_that_fails_after_tracking_leaves_the_whole_state_as_it_was() {
    // The limit guard off: on this held state it would brake every tick and, as its
    // anti-windup, keep q_I at zero, and the rollback of q_I would test nothing.
    let mut ctrl = controller_with(
        |s| s.limit_guard.enabled = false,
        ControllerParams::paper(3),
    );
    let (q, v, obstacles) = ([0.3, 0.6, 0.9], [0.1, -0.2, 0.05], [obstacle()]);
    for k in 0..50 {
        ctrl.step(&input(k as f64 * 0.002, &q, &v, &obstacles))
            .unwrap();
    }
    let state = ctrl.state().clone();
    let s = ctrl.sensitivities().clone();
    assert!(state.tau_o.iter().any(|t| *t != 0.0) && s.iter().any(|x| *x != 0.0));
    assert!(state.error_integral.iter().any(|x| *x != 0.0));
    // A finite target velocity whose K_D term overflows: the error integral has already been
    // advanced when the torque comes out infinite.
    let error = ctrl
        .step(&ControlInput {
            target: TaskTarget {
                position: TARGET.position,
                velocity: [1e307, 0.0, 0.0],
            },
            ..input(0.1, &q, &v, &obstacles)
        })
        .unwrap_err();
    assert!(
        matches!(error, StepError::NonFiniteTorque { .. }),
        "{error}"
    );
    let after = ctrl.state();
    assert_eq!(after.error_integral, state.error_integral);
    assert_eq!(after.tau_o, state.tau_o);
    assert_eq!(after.previous_error, state.previous_error);
    assert_eq!(after.ticks, state.ticks);
    assert_eq!(ctrl.sensitivities(), &s);
}

#[test]
fn the_guards_inertia_and_gravity_bounds_hold_in_every_pose() {
    use telesync_core::control::analysis::diagonal_inertia_bound;
    use telesync_core::dynamics::{forward_kinematics_and_gravity, mass_matrix};
    let mut random = Random(5);
    for model in [paper_slave(), uniform_chain(7)] {
        let bounds = diagonal_inertia_bound(&model);
        let mut data = telesync_core::RobotData::<f64>::new(&model);
        let mut tightest = 0.0_f64;
        for _ in 0..2000 {
            let q: Vec<f64> = (0..model.dof())
                .map(|_| std::f64::consts::PI * (2.0 * random.uniform() - 1.0))
                .collect();
            mass_matrix(&model, &mut data, &q);
            let diagonal: Vec<f64> = (0..model.dof()).map(|i| data.mass_matrix[(i, i)]).collect();
            forward_kinematics_and_gravity(&model, &mut data, &q);
            for (i, &(inertia, gravity)) in bounds.iter().enumerate() {
                assert!(
                    diagonal[i] <= inertia,
                    "{}: M[{i},{i}] = {} > {inertia}",
                    model.name,
                    diagonal[i]
                );
                assert!(
                    data.tau[i].abs() <= gravity + 1e-12,
                    "{}: |G[{i}]| = {} > {gravity}",
                    model.name,
                    data.tau[i].abs()
                );
                tightest = tightest.max(diagonal[i] / inertia);
            }
        }
        eprintln!(
            "{}: M_ii reaches {:.3} of its bound at most",
            model.name, tightest
        );
        // A bound is useful only if it is not far above what the arm reaches.
        assert!(
            tightest > 0.5,
            "{}: the bound is loose ({tightest})",
            model.name
        );
    }
}

/// A seeded generator (SplitMix64).
struct Random(u64);

impl Random {
    fn bits(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn uniform(&mut self) -> f64 {
        (self.bits() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A reading: mostly moderate, sometimes huge, NaN or infinite.
    fn reading(&mut self, scale: f64) -> f64 {
        match self.bits() % 16 {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => f64::NEG_INFINITY,
            3 => 1e300,
            4 => -1e300,
            5 => 1e150 * (self.uniform() - 0.5),
            _ => scale * (2.0 * self.uniform() - 1.0),
        }
    }
}

/// Steps `slave`'s controller `steps` times with random readings; every torque returned must be
/// finite and within the effort limits. Returns (accepted, rejected) steps.
fn fuzz(slave: RobotModel, steps: usize, seed: u64) -> (usize, usize) {
    let n = slave.dof();
    let efforts: Vec<f64> = slave.effort_limits().collect();
    let mut params = ControllerParams::paper(n);
    params.gravity_compensation = seed.is_multiple_of(2);
    let mut ctrl = Controller::new(slave, params).unwrap();
    let mut random = Random(seed);
    let (mut q, mut v) = (vec![0.0; n], vec![0.0; n]);
    let mut obstacles = Vec::with_capacity(4);
    let (mut clock, mut accepted, mut rejected) = (0.0, 0, 0);
    for k in 0..steps {
        // Mostly a plausible reading, now and then a wild one.
        let wild = random.bits().is_multiple_of(4);
        for i in 0..n {
            q[i] = if wild {
                random.reading(3.0)
            } else {
                2.6 * (2.0 * random.uniform() - 1.0)
            };
            v[i] = if wild {
                random.reading(20.0)
            } else {
                5.0 * (2.0 * random.uniform() - 1.0)
            };
        }
        // The loop's clock, now and then a wild or a repeated time.
        let wild_time = random.bits().is_multiple_of(64);
        let time = if wild_time {
            random.reading(1e3)
        } else if random.bits().is_multiple_of(64) {
            clock
        } else {
            clock + 0.002
        };
        let mut target = TARGET;
        for axis in 0..3 {
            target.position[axis] = if wild {
                random.reading(0.5)
            } else {
                0.4 * (2.0 * random.uniform() - 1.0)
            };
            target.velocity[axis] = if wild { random.reading(1.0) } else { 0.0 };
        }
        obstacles.clear();
        for _ in 0..random.bits() % 4 {
            obstacles.push(ObstacleObservation {
                position: Vector3::new(
                    random.reading(0.4),
                    random.reading(0.4),
                    random.reading(0.1),
                ),
                radius: random.reading(0.05).abs(),
                stamp: random.reading(1.0),
            });
        }
        match ctrl.step(&ControlInput {
            time,
            q: &q,
            v: &v,
            target,
            obstacles: &obstacles,
        }) {
            Ok(report) => {
                accepted += 1;
                clock = time;
                for (i, t) in report.tau.iter().enumerate() {
                    assert!(
                        t.is_finite() && t.abs() <= efforts[i],
                        "step {k}: τ[{i}] = {t} from q {q:?}, v {v:?}, target {target:?}"
                    );
                }
                assert!(report.tau_o.iter().all(|t| t.is_finite()));
            }
            Err(_) => rejected += 1,
        }
        // A wild time accepted leaves the clock where later ticks cannot follow: start again.
        if random.bits().is_multiple_of(5000) || clock.abs() > 1e6 {
            ctrl.reset();
            clock = 0.0;
        }
    }
    (accepted, rejected)
}

#[test]
fn no_reading_makes_the_step_panic_or_send_an_unsafe_torque() {
    let cases = [
        (paper_slave(), 80_000, 1),
        (paper_slave(), 40_000, 2),
        (uniform_chain(7), 20_000, 3),
    ];
    let mut total = 0;
    for (slave, steps, seed) in cases {
        let name = slave.name.clone();
        let (accepted, rejected) = fuzz(slave, steps, seed);
        eprintln!("fuzz {name} (seed {seed}): {steps} steps, {accepted} torques sent, {rejected} readings refused");
        assert!(
            accepted > steps / 4 && rejected > steps / 20,
            "the fuzz explores both outcomes"
        );
        total += steps;
    }
    eprintln!("fuzz: {total} controller steps in all");
    assert!(total >= 100_000);
}
