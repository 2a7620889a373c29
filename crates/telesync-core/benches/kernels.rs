//! Benchmarks of the numerical kernels: dynamics in f64 and with dual directions, the controller
//! step and its parts. `cargo bench -p telesync-core`; divan reports allocations per iteration.

use std::hint::black_box;

use nalgebra::Vector3;
use telesync_core::control::analysis::OperatingPoint;
use telesync_core::control::{
    ControlInput, Controller, ControllerParams, ObstacleObservation, SafetyParams, StepStatus,
    TaskTarget,
};
use telesync_core::dynamics::{articulated_body_forward_dynamics, forward_dynamics};
use telesync_core::kinematics::forward_kinematics;
use telesync_core::robots::{paper_slave, uniform_chain};
use telesync_core::scalar::{seeded, Dual};
use telesync_core::{RobotData, RobotModel};

#[global_allocator]
static ALLOC: divan::AllocProfiler = divan::AllocProfiler::system();

fn main() {
    divan::main();
}

fn state(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let q = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
    let v = (0..n).map(|i| 0.2 - 0.05 * i as f64).collect();
    let tau = (0..n).map(|i| 0.5 - 0.1 * i as f64).collect();
    (q, v, tau)
}

fn dual_state<const N: usize>(x: &[f64]) -> Vec<Dual<N>> {
    x.iter()
        .enumerate()
        .map(|(i, &xi)| {
            let mut e = [0.0; N];
            e[i % N] = 1.0;
            seeded(xi, e)
        })
        .collect()
}

#[divan::bench]
fn planar3_forward_dynamics_f64(bencher: divan::Bencher) {
    let model = paper_slave();
    let mut data = RobotData::<f64>::new(&model);
    let (q, v, tau) = state(3);
    bencher.bench_local(|| forward_dynamics(&model, &mut data, black_box(&q), &v, &tau).unwrap());
}

/// The same q̈ by the articulated-body algorithm (the plant's for planar chains).
#[divan::bench]
fn planar3_articulated_body_f64(bencher: divan::Bencher) {
    let model = paper_slave();
    let mut data = RobotData::<f64>::new(&model);
    let (q, v, tau) = state(3);
    bencher.bench_local(|| {
        articulated_body_forward_dynamics(&model, &mut data, black_box(&q), &v, &tau).unwrap()
    });
}

#[divan::bench]
fn planar3_forward_dynamics_dual3(bencher: divan::Bencher) {
    let model = paper_slave();
    let mut data = RobotData::<Dual<3>>::new(&model);
    let (q, v, tau) = state(3);
    let (q, v, tau) = (
        dual_state::<3>(&q),
        dual_state::<3>(&v),
        dual_state::<3>(&tau),
    );
    bencher.bench_local(|| forward_dynamics(&model, &mut data, black_box(&q), &v, &tau).unwrap());
}

/// The articulated-body algorithm with three dual directions (no kinematics first).
#[divan::bench]
fn planar3_articulated_body_dual3(bencher: divan::Bencher) {
    let model = paper_slave();
    let mut data = RobotData::<Dual<3>>::new(&model);
    let (q, v, tau) = state(3);
    let (q, v, tau) = (
        dual_state::<3>(&q),
        dual_state::<3>(&v),
        dual_state::<3>(&tau),
    );
    bencher.bench_local(|| {
        articulated_body_forward_dynamics(&model, &mut data, black_box(&q), &v, &tau).unwrap()
    });
}

/// The same kernels and step on the paper's slave by the general (6-D) algorithms
/// (`RobotModel::without_planar_kernel`): what the planar kernel replaces.
mod planar3_general {
    use super::*;

    fn slave() -> RobotModel {
        paper_slave().without_planar_kernel()
    }

    #[divan::bench]
    fn forward_dynamics_f64(bencher: divan::Bencher) {
        let model = slave();
        let mut data = RobotData::<f64>::new(&model);
        let (q, v, tau) = state(3);
        bencher
            .bench_local(|| forward_dynamics(&model, &mut data, black_box(&q), &v, &tau).unwrap());
    }

    #[divan::bench]
    fn articulated_body_f64(bencher: divan::Bencher) {
        let model = slave();
        let mut data = RobotData::<f64>::new(&model);
        let (q, v, tau) = state(3);
        bencher.bench_local(|| {
            articulated_body_forward_dynamics(&model, &mut data, black_box(&q), &v, &tau).unwrap()
        });
    }

    #[divan::bench]
    fn forward_dynamics_dual3(bencher: divan::Bencher) {
        let model = slave();
        let mut data = RobotData::<Dual<3>>::new(&model);
        let (q, v, tau) = state(3);
        let (q, v, tau) = (
            dual_state::<3>(&q),
            dual_state::<3>(&v),
            dual_state::<3>(&tau),
        );
        bencher
            .bench_local(|| forward_dynamics(&model, &mut data, black_box(&q), &v, &tau).unwrap());
    }

    #[divan::bench]
    fn controller_step(bencher: divan::Bencher) {
        bench_step(bencher, slave(), ControllerParams::paper(3));
    }
}

/// All 3n = 9 directions (∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂τ), what Pinocchio's `computeABADerivatives`
/// returns (see `pinocchio_compare.py`).
#[divan::bench]
fn planar3_forward_dynamics_dual9(bencher: divan::Bencher) {
    let model = paper_slave();
    let mut data = RobotData::<Dual<9>>::new(&model);
    let (q, v, tau) = state(3);
    let seed = |x: &[f64], offset: usize| -> Vec<Dual<9>> {
        x.iter()
            .enumerate()
            .map(|(i, &xi)| {
                let mut e = [0.0; 9];
                e[offset + i] = 1.0;
                seeded(xi, e)
            })
            .collect()
    };
    let (q, v, tau) = (seed(&q, 0), seed(&v, 3), seed(&tau, 6));
    bencher.bench_local(|| forward_dynamics(&model, &mut data, black_box(&q), &v, &tau).unwrap());
}

#[divan::bench]
fn planar3_kinematics_dual8(bencher: divan::Bencher) {
    let model = paper_slave();
    let mut data = RobotData::<Dual<8>>::new(&model);
    let (q, _, _) = state(3);
    let q = dual_state::<8>(&q);
    bencher.bench_local(|| forward_kinematics(&model, &mut data, black_box(&q)));
}

/// A controller whose optimal term runs on every step: the bench holds the state still, which
/// the divergence monitor would read as a runaway and answer by holding the term off (a step
/// that skips the sensitivities, and not the one to time).
fn controller_for(model: RobotModel, params: ControllerParams) -> Controller {
    let mut safety = SafetyParams::for_model(&model, &params);
    safety.monitor.enabled = false;
    Controller::with_safety(model, params, safety).unwrap()
}

fn bench_step(bencher: divan::Bencher, model: RobotModel, params: ControllerParams) {
    let n = model.dof();
    let mut ctrl = controller_for(model, params);
    let (q, v, _) = state(n);
    let obstacles = [ObstacleObservation {
        position: Vector3::new(0.05, -0.2, 0.0),
        radius: 0.02,
        stamp: 0.0,
    }];
    let mut t = 0.0;
    bencher.bench_local(|| {
        t += 0.002;
        let input = ControlInput {
            time: t,
            q: &q,
            v: &v,
            target: TaskTarget::still([0.2, -0.3, 0.0]),
            obstacles: &obstacles,
        };
        let report = ctrl.step(black_box(&input)).unwrap();
        assert_ne!(report.status, StepStatus::OptimalTermHeld);
        report.tau[0]
    });
}

#[divan::bench]
fn planar3_controller_step(bencher: divan::Bencher) {
    bench_step(bencher, paper_slave(), ControllerParams::paper(3));
}

#[divan::bench]
fn planar3_controller_step_pid_only(bencher: divan::Bencher) {
    let mut params = ControllerParams::paper(3);
    params.optimal_term = false;
    bench_step(bencher, paper_slave(), params);
}

#[divan::bench]
fn planar3_linearize(bencher: divan::Bencher) {
    let mut cl = telesync_core::control::analysis::ClosedLoop::new(
        paper_slave(),
        ControllerParams::paper(3),
    )
    .unwrap();
    let (q, v, _) = state(3);
    let target = TaskTarget::still([0.2, -0.3, 0.0]);
    bencher.bench_local(|| {
        let point = OperatingPoint {
            target: &target,
            q: black_box(&q),
            v: &v,
            error_integral: &[0.0, 0.0],
            tau_o: &[0.0; 3],
        };
        cl.linearize(&point).unwrap().qdd[0]
    });
}

#[divan::bench(args = [3, 7, 14, 28])]
fn planar_chain_controller_step(bencher: divan::Bencher, n: usize) {
    bench_step(bencher, uniform_chain(n), ControllerParams::paper(n));
}

/// The parts of the 3-DOF step, each at the bench's state: the kinematics and Jacobian, the
/// control torque (with gravity compensation), the pass along S (forward dynamics, the stiff
/// part, the dual-number residual and objective) and the implicit–explicit step of S.
mod planar3_step_parts {
    use super::*;
    use telesync_core::control::analysis::{ClosedLoop, SensitivityIntegrator};

    const TARGET: TaskTarget = TaskTarget {
        position: [0.2, -0.3, 0.0],
        velocity: [0.0; 3],
    };

    /// The operating point at (q, q̇), q_I = 0 and τ_O = 0.
    fn point<'a>(q: &'a [f64], v: &'a [f64]) -> OperatingPoint<'a> {
        OperatingPoint {
            target: &TARGET,
            q,
            v,
            error_integral: &[0.0; 2],
            tau_o: &[0.0; 3],
        }
    }

    fn closed_loop() -> (ClosedLoop, Vec<f64>, Vec<f64>) {
        let cl = ClosedLoop::new(paper_slave(), ControllerParams::paper(3)).unwrap();
        let (q, v, _) = state(3);
        (cl, q, v)
    }

    /// S as a run leaves it after a while (any finite S costs the same).
    fn sensitivities() -> SensitivityIntegrator {
        let mut integrator = SensitivityIntegrator::new(3, 2);
        for (k, s) in integrator.s.iter_mut().enumerate() {
            *s = 0.01 * (k as f64 - 10.0);
        }
        integrator
    }

    #[divan::bench]
    fn kinematics(bencher: divan::Bencher) {
        let (mut cl, q, _) = closed_loop();
        bencher.bench_local(|| {
            let _ = cl.kinematics(black_box(&q));
        });
    }

    #[divan::bench]
    fn torque(bencher: divan::Bencher) {
        let (mut cl, q, v) = closed_loop();
        let kinematics = cl.kinematics(&q);
        bencher.bench_local(|| {
            let _ = cl.control_torque(kinematics, &point(&q, black_box(&v)));
            cl.torque[0]
        });
    }

    #[divan::bench]
    fn sensitivity_rates(bencher: divan::Bencher) {
        let (mut cl, q, v) = closed_loop();
        let s = sensitivities().s;
        let obstacles = [ObstacleObservation {
            position: Vector3::new(0.05, -0.2, 0.0),
            radius: 0.02,
            stamp: 0.0,
        }];
        let torque = cl.evaluate_torque(&point(&q, &v));
        bencher.bench_local(|| {
            let point = point(black_box(&q), &v);
            let dynamics = cl.dynamics(torque, &point).unwrap();
            cl.sensitivity_rates(dynamics, &point, &s, &obstacles)
                .objective
        });
    }

    #[divan::bench]
    fn sensitivity_step(bencher: divan::Bencher) {
        let (mut cl, q, v) = closed_loop();
        let s = sensitivities().s;
        let point = point(&q, &v);
        let torque = cl.evaluate_torque(&point);
        let dynamics = cl.dynamics(torque, &point).unwrap();
        let rates = cl.sensitivity_rates(dynamics, &point, &s, &[]).clone();
        let mut integrator = sensitivities();
        bencher.bench_local(|| {
            integrator.s.copy_from(&s);
            integrator
                .step_implicit_explicit(&(&rates.stiff).into(), &rates.rate_v, black_box(0.002))
                .unwrap();
            integrator.s[0]
        });
    }
}
