//! The null-space damping −K_N N(q) q̇ in the closed-loop model: the derivatives the
//! sensitivities are integrated with (A = ∂f/∂ξ, B = ∂f/∂τ_O, and S itself) against finite
//! differences of the closed loop with the term on, and the energy it takes.

mod common;

use nalgebra::{DMatrix, Vector3};
use telesync_core::control::analysis::{ClosedLoop, OperatingPoint};
use telesync_core::control::{
    ControllerParams, SensitivityScheme, TaskTarget, NULL_SPACE_REGULARIZATION,
};
use telesync_core::integrate::{rk4_step_first_order, Rk4FirstOrderStages};
use telesync_core::kinematics::{forward_kinematics, tool_jacobian};
use telesync_core::robots::paper_slave;
use telesync_core::RobotData;

/// The paper's parameters on `axes` (m = 1 leaves a two-dimensional null space on the
/// three-joint slave, m = 2 one), with the null space damped by `damping`.
fn damped(axes: &[usize], damping: f64, compensation: bool) -> ControllerParams {
    let m = axes.len();
    ControllerParams {
        task_axes: axes.to_vec(),
        kp: vec![1000.0; m],
        kd: vec![70.0; m],
        ki: vec![50.0; m],
        master_offset: vec![0.0; m],
        null_space_damping: damping,
        gravity_compensation: compensation,
        ..ControllerParams::paper(3)
    }
}

#[test]
fn the_state_matrix_with_null_space_damping_matches_finite_differences_of_the_closed_loop() {
    for (axes, compensation) in [(vec![0, 1], false), (vec![1], true), (vec![0, 1], true)] {
        let params = damped(&axes, 0.8, compensation);
        let m = axes.len();
        let mut closed_loop = ClosedLoop::new(paper_slave(), params).unwrap();
        let (target, tv) = ([0.2, -0.3, 0.0], [0.01, -0.02, 0.0]);
        // Fast joints, so that N(q)'s variation with q and the velocity term both weigh.
        let mut xi = vec![0.4, -0.9, 1.0, 1.7, -1.3, 2.2];
        xi.extend_from_slice(&[0.01, -0.02][..m]);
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
        let lin = closed_loop.linearize(&point).unwrap();
        let (a, b) = (lin.state_matrix(), lin.dqdd_dtau.clone());
        // The term is there: ∂q̈/∂q̇ differs from the undamped loop's.
        let mut undamped =
            ClosedLoop::new(paper_slave(), damped(&axes, 0.0, compensation)).unwrap();
        let a0 = undamped.linearize(&point).unwrap().state_matrix();
        assert!(
            (&a - &a0).amax() > 1.0,
            "{axes:?}: the damping does not show in A"
        );
        common::assert_linearization_matches_finite_differences(
            &mut closed_loop,
            (target, tv),
            &xi,
            p,
            (&a, &b),
            &format!("{axes:?}"),
        );
    }
}

#[test]
fn sensitivities_with_null_space_damping_match_finite_differences_of_the_closed_loop() {
    for scheme in [
        SensitivityScheme::ImplicitTrapezoid,
        SensitivityScheme::ImplicitExplicit,
    ] {
        for axes in [vec![0, 1], vec![1]] {
            sensitivity_check(scheme, &axes);
        }
    }
}

/// S integrated on-line beside the closed loop against central differences of the closed loop's
/// state after 0.5 s in each τ_O,j.
fn sensitivity_check(scheme: SensitivityScheme, axes: &[usize]) {
    let m = axes.len();
    let mut xi0 = vec![0.3, -0.8, 1.2, 0.5, -0.2, 0.1];
    xi0.extend_from_slice(&[0.01, -0.02][..m]);
    let (s, fd) =
        common::sensitivities_and_finite_differences(damped(axes, 0.8, false), scheme, &xi0);
    let relative = (&fd - &s).norm() / fd.norm();
    eprintln!(
        "{scheme:?}, task axes {axes:?}, K_N = 0.8: S vs closed-loop finite differences: \
         relative error {relative:.2e}, |S| = {:.3}",
        fd.norm()
    );
    assert!(fd.norm() > 1e-2, "the sensitivities are trivial");
    assert!(
        relative < 1e-4,
        "{scheme:?}, {axes:?}: relative error {relative:e}\nS = {s}\nFD = {fd}"
    );
}

#[test]
fn with_the_task_gains_off_the_null_space_damping_takes_the_power_k_n_times_the_null_speed_squared()
{
    // τ = −K_N N(q) q̇ + G(q) alone (K_P = K_D = K_I = 0, τ_O = 0): with gravity compensated the
    // arm's energy is its kinetic energy E = ½ q̇ᵀ M q̇, whose rate is
    //   Ė = q̇ᵀ (τ − G − C q̇ − B q̇) = −K_N q̇ᵀ N q̇ − q̇ᵀ B q̇ ≤ 0   (q̇ᵀ (½ Ṁ − C) q̇ = 0),
    // N computed here independently, by nalgebra's pseudo-inverse route. Started in the null
    // space (q̇ along J_xᵀ × J_yᵀ, which leaves the tool still), the damping dominates friction.
    let slave = paper_slave();
    let (damping, friction) = (0.5, slave.joints[0].damping);
    assert!(slave.joints.iter().all(|j| j.damping == friction));
    let q0 = [0.4, -0.9, 1.0];
    let mut data = RobotData::<f64>::new(&slave);
    let projector = |data: &mut RobotData<f64>, q: &[f64]| {
        forward_kinematics(&slave, data, q);
        tool_jacobian(&slave, data);
        let j = DMatrix::from_fn(2, 3, |k, i| data.jacobian[(k, i)]);
        let eps2 = NULL_SPACE_REGULARIZATION * NULL_SPACE_REGULARIZATION;
        let gram = &j * j.transpose() + DMatrix::identity(2, 2) * eps2;
        DMatrix::identity(3, 3) - j.transpose() * gram.try_inverse().unwrap() * &j
    };
    let n0 = projector(&mut data, &q0);
    let row = |k: usize| Vector3::new(n0[(k, 0)], n0[(k, 1)], n0[(k, 2)]);
    // N has rank ≈ 1 here: any of its columns spans the null space.
    let null = row(0).normalize() * 2.0;
    let mut params = damped(&[0, 1], damping, true);
    params.kp = vec![0.0; 2];
    params.kd = vec![0.0; 2];
    params.ki = vec![0.0; 2];
    let mut closed_loop = ClosedLoop::new(slave.clone(), params).unwrap();
    let mut xi = vec![q0[0], q0[1], q0[2], null.x, null.y, null.z, 0.0, 0.0];
    let mut stages = Rk4FirstOrderStages::new(8);
    let dt = 1e-4;
    // (E, P_damping, P_friction) at the state in `xi`.
    let mut measure = |xi: &[f64]| {
        let n = projector(&mut data, &xi[..3]);
        telesync_core::dynamics::mass_matrix(&slave, &mut data, &xi[..3]);
        let v = nalgebra::DVector::from_column_slice(&xi[3..6]);
        let energy = 0.5 * v.dot(&(&data.mass_matrix * &v));
        (energy, -damping * v.dot(&(&n * &v)), -friction * v.dot(&v))
    };
    let mut before = measure(&xi);
    let start = before;
    assert!(
        start.1 < 5.0 * start.2,
        "the start is not in the null space: {start:?}"
    );
    let mut worst: f64 = 0.0;
    for _ in 0..2000 {
        rk4_step_first_order(&mut xi, &mut stages, dt, |x, f| {
            closed_loop.rate(&TaskTarget::default(), x, &[0.0; 3], f)
        })
        .unwrap();
        let after = measure(&xi);
        let rate = (after.0 - before.0) / dt;
        let power = 0.5 * (before.1 + before.2 + after.1 + after.2);
        assert!(
            after.0 <= before.0,
            "the energy rose: {before:?} → {after:?}"
        );
        worst = worst.max((rate - power).abs() / (start.1 + start.2).abs());
        before = after;
    }
    eprintln!(
        "E {:.5} J → {:.5} J in 0.2 s; |Ė − P| ≤ {worst:.2e} of the starting power",
        start.0, before.0
    );
    assert!(worst < 1e-3, "Ė differs from −K_N q̇ᵀNq̇ − q̇ᵀBq̇ by {worst:e}");
}
