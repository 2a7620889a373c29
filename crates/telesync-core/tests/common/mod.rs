//! What several test files check the same way.

use nalgebra::DMatrix;
use telesync_core::control::analysis::{ClosedLoop, OperatingPoint, SensitivityIntegrator};
use telesync_core::control::{ControllerParams, SensitivityScheme, TaskTarget};
use telesync_core::integrate::{rk4_step_first_order, Rk4FirstOrderStages};
use telesync_core::robots::paper_slave;

/// The sensitivities S = ∂ξ/∂τ_O of the paper's slave under `params`, integrated on-line by
/// `scheme` beside the closed loop for 0.5 s from ξ₀ = (q, q̇, q_I) = `xi0` (the integral part
/// as long as the task), against central differences of the closed loop's state in each τ_O,j.
/// Returns (S, the finite differences), each (6 + m) × 3.
pub fn sensitivities_and_finite_differences(
    params: ControllerParams,
    scheme: SensitivityScheme,
    xi0: &[f64],
) -> (DMatrix<f64>, DMatrix<f64>) {
    let m = params.task_axes.len();
    let dim = 6 + m;
    assert_eq!(xi0.len(), dim, "ξ₀ is (q, q̇, q_I)");
    let mut closed_loop = ClosedLoop::new(paper_slave(), params).unwrap();
    let target = TaskTarget::still([0.2, -0.3, 0.0]);
    let p = [0.05, -0.03, 0.02];
    let (dt, duration): (f64, f64) = (2.5e-5, 0.5);
    let steps = (duration / dt).round() as usize;
    let integrate =
        |closed_loop: &mut ClosedLoop, p: &[f64], mut s: Option<&mut SensitivityIntegrator>| {
            let mut xi = xi0.to_vec();
            let mut stages = Rk4FirstOrderStages::new(dim);
            for _ in 0..steps {
                if let Some(s) = s.as_deref_mut() {
                    let point = OperatingPoint {
                        target: &target,
                        q: &xi[..3],
                        v: &xi[3..6],
                        error_integral: &xi[6..],
                        tau_o: p,
                    };
                    match scheme {
                        SensitivityScheme::ImplicitTrapezoid => {
                            let lin = closed_loop.linearize(&point).unwrap();
                            s.step_trapezoid(lin, dt).unwrap();
                        }
                        SensitivityScheme::ImplicitExplicit => {
                            let torque = closed_loop.evaluate_torque(&point);
                            let dynamics = closed_loop.dynamics(torque, &point).unwrap();
                            let rates = closed_loop.sensitivity_rates(dynamics, &point, &s.s, &[]);
                            s.step_implicit_explicit(&(&rates.stiff).into(), &rates.rate_v, dt)
                                .unwrap();
                        }
                    }
                }
                rk4_step_first_order(&mut xi, &mut stages, dt, |x, f| {
                    closed_loop.rate(&target, x, p, f)
                })
                .unwrap();
            }
            xi
        };
    let mut sens = SensitivityIntegrator::new(3, m);
    integrate(&mut closed_loop, &p, Some(&mut sens));
    let h = 1e-4;
    let mut fd = DMatrix::zeros(dim, 3);
    for j in 0..3 {
        let (mut pp, mut pm) = (p, p);
        pp[j] += h;
        pm[j] -= h;
        let xp = integrate(&mut closed_loop, &pp, None);
        let xm = integrate(&mut closed_loop, &pm, None);
        for i in 0..dim {
            fd[(i, j)] = (xp[i] - xm[i]) / (2.0 * h);
        }
    }
    (sens.s.clone(), fd)
}

/// Asserts that A = ∂f/∂ξ and B = ∂q̈/∂τ_O of the closed loop's rate f at (ξ, τ_O = `p`) match
/// central differences of `closed_loop.rate` (step 1e-6, to 1e-5 relative); `label` names the
/// case in a failure. A is (6 + m) × (6 + m), B 3 × 3.
pub fn assert_linearization_matches_finite_differences(
    closed_loop: &mut ClosedLoop,
    (target, target_velocity): ([f64; 3], [f64; 3]),
    xi: &[f64],
    p: [f64; 3],
    (a, b): (&DMatrix<f64>, &DMatrix<f64>),
    label: &str,
) {
    let target = TaskTarget {
        position: target,
        velocity: target_velocity,
    };
    let dim = xi.len();
    let h = 1e-6;
    let (mut fp, mut fm) = (vec![0.0; dim], vec![0.0; dim]);
    for j in 0..dim {
        let (mut xp, mut xm) = (xi.to_vec(), xi.to_vec());
        xp[j] += h;
        xm[j] -= h;
        closed_loop.rate(&target, &xp, &p, &mut fp).unwrap();
        closed_loop.rate(&target, &xm, &p, &mut fm).unwrap();
        for i in 0..dim {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            assert!(
                (fd - a[(i, j)]).abs() < 1e-5 * (1.0 + fd.abs()),
                "{label}: A[{i},{j}] = {} vs {fd}",
                a[(i, j)]
            );
        }
    }
    for j in 0..3 {
        let (mut pp, mut pm) = (p, p);
        pp[j] += h;
        pm[j] -= h;
        closed_loop.rate(&target, xi, &pp, &mut fp).unwrap();
        closed_loop.rate(&target, xi, &pm, &mut fm).unwrap();
        for i in 0..3 {
            let fd = (fp[3 + i] - fm[3 + i]) / (2.0 * h);
            assert!(
                (fd - b[(i, j)]).abs() < 1e-5 * (1.0 + fd.abs()),
                "{label}: B[{i},{j}] = {} vs {fd}",
                b[(i, j)]
            );
        }
    }
}
