//! Joint damping in the task's null space, τ_N = −K_N N(q) q̇, generic over the scalar.
//!
//! The Cartesian PID acts on the m task coordinates only. On a redundant slave (n > m) the
//! motions that leave the tool still, the null space of the task Jacobian J (m × n), are held by
//! nothing but the joints' own friction: under gravity compensation they are a free double
//! integrator. The optimal term drives exactly these motions (that is what redundancy is for), so
//! without a damping of its own the null space drifts at the speed τ_O / B gives, the
//! sensitivities S = ∂ξ/∂τ_O grow as t / B, and the arm ends up in poses and speeds where the
//! joint-limit guard acts and the model behind S no longer holds (a Panda on the paper's x-y task:
//! errors of a metre and the monitor resetting the optimal term again and again).
//!
//! The term. With the damped pseudo-inverse J⁺ = Jᵀ G⁻¹, G = J Jᵀ + ε² I (m × m, ε =
//! [`NULL_SPACE_REGULARIZATION`]),
//!
//!   N(q) = I − J⁺ J = I − Jᵀ (J Jᵀ + ε² I)⁻¹ J,   τ_N = −K_N N(q) q̇,
//!
//! K_N = [`super::ControllerParams::null_space_damping`] (N·m·s/rad). N is the orthogonal
//! (Euclidean) projector onto the null space, not the dynamically consistent one
//! I − Jᵀ J̄ᵀ, J̄ = M⁻¹ Jᵀ (J M⁻¹ Jᵀ)⁻¹, for two reasons:
//!
//! - Passivity whatever the pose. N is symmetric with eigenvalues ε² / (σ_k² + ε²) ∈ (0, 1] along
//!   J's singular directions (σ_k its singular values) and 1 on its kernel, so the power the term
//!   takes is q̇ᵀ τ_N = −K_N q̇ᵀ N q̇ ≤ 0: it only ever removes energy, also at and near a
//!   singularity of J (ε keeps G invertible there). The dynamically consistent projector is not
//!   symmetric, and −K_N (I − Jᵀ J̄ᵀ) q̇ has no sign; its passive form −(I − Jᵀ J̄ᵀ) M K_N
//!   (I − J̄ J) q̇ needs M and M⁻¹ in every derivative pass.
//! - Its derivatives are cheap: N needs J alone, which the dual-number passes already lift, and
//!   an m × m solve (m ≤ 3). The dynamically consistent projector would put the mass matrix and
//!   its Cholesky factor into dual numbers on every pass.
//!
//! What it costs: τ_N is not invisible to the task. J M⁻¹ τ_N ≠ 0 in general, a small
//! acceleration of the tool that the PID rejects; since J N = ε² G⁻¹ J ≈ 0, τ_N is zero when the
//! arm moves with the least joint speed for its tool velocity (q̇ = J⁺ ẋ), and grows only with
//! the null-space part N q̇ of the motion. K_N = 0 (the default of
//! [`super::ControllerParams::paper`]) is the paper's law exactly.
//!
//! The gain's bound. The torque is held over the control period T. Along a null-space direction
//! of inertia μ the term alone gives q̇⁺ = (1 − K_N T / μ) q̇ from tick to tick: stable for
//! K_N < 2 μ / T, without overshoot for K_N < μ / T. The lightest direction sets the bound,
//! 2 λ_min(M) / T at worst: for the Panda (`arm7`, λ_min(M) ≈ 0.0047 kg·m² at the ready pose, its
//! flange joint, which the x-y task leaves entirely in the null space) 4.7 N·m·s/rad at 2 ms. On
//! the paper's x-y task arm7 tracks as well with the optimal term as without for K_N from 1 to 3;
//! at 5 the held torque overshoots and the joint-limit guard acts on most ticks; below 1 the
//! optimal term still drives the null space into the guard. With K_N > 0 the null-space part of
//! S grows as t / K_N under a held τ_O instead of t / B.
//!
//! In the model. τ_N is part of the control torque τ_c of the closed loop ξ̇ = f(ξ, τ_O) (see
//! [`super::closed_loop`]); being generic over the scalar it is differentiated with the rest of
//! τ_c by the dual-number passes, J's variation with q included. Its linear part −M⁻¹ K_N N at
//! fixed q joins the stiff part L of the implicit–explicit sensitivity step (beside the PID's
//! −M⁻¹ Jᵀ K_D J and friction), so that a large K_N on a light joint does not make the
//! explicit remainder unstable.

use nalgebra::DMatrix;

use super::ControllerParams;
use crate::{Real, RobotData};

/// ε of the damped pseudo-inverse, G = J Jᵀ + ε² I (m): the projector N differs from the exact
/// one by O(ε² / σ_min²) away from singularities (10⁻³ at σ_min = 0.3 m) and stays defined at
/// them.
pub const NULL_SPACE_REGULARIZATION: f64 = 0.01;

/// G⁻¹ y for the m × m Gram matrix G = J Jᵀ + ε² I of the task rows of `jacobian(axis, j)`, by
/// a Cholesky factorization on the stack (m ≤ 3; G is positive definite for ε > 0). `y` holds y
/// on entry and G⁻¹ y on return.
fn solve_gram<T: Real>(m: usize, n: usize, jacobian: impl Fn(usize, usize) -> T, y: &mut [T; 3]) {
    let eps2 = NULL_SPACE_REGULARIZATION * NULL_SPACE_REGULARIZATION;
    let mut l = [[T::zero(); 3]; 3];
    for r in 0..m {
        for c in 0..=r {
            let mut g = if r == c { T::cst(eps2) } else { T::zero() };
            for j in 0..n {
                g += jacobian(r, j) * jacobian(c, j);
            }
            for k in 0..c {
                g -= l[r][k] * l[c][k];
            }
            l[r][c] = if r == c { g.sqrt() } else { g / l[c][c] };
        }
    }
    for r in 0..m {
        for k in 0..r {
            let t = l[r][k] * y[k];
            y[r] -= t;
        }
        y[r] /= l[r][r];
    }
    for r in (0..m).rev() {
        for k in r + 1..m {
            let t = l[k][r] * y[k];
            y[r] -= t;
        }
        y[r] /= l[r][r];
    }
}

/// Adds τ_N = −K_N N(q) q̇ to `tau` (n), N from the tool Jacobian in `data` on the task axes;
/// nothing with K_N = 0. N q̇ = q̇ − Jᵀ G⁻¹ (J q̇), without forming N.
pub(crate) fn add_null_space_damping<T: Real>(
    params: &ControllerParams,
    data: &RobotData<T>,
    v: &[T],
    tau: &mut [T],
) {
    let gain = params.null_space_damping;
    if gain == 0.0 {
        return;
    }
    let n = v.len();
    let m = params.task_dim();
    let axes = &params.task_axes;
    let jacobian = |k: usize, j: usize| data.jacobian[(axes[k], j)];
    let mut y = [T::zero(); 3];
    for k in 0..m {
        for j in 0..n {
            y[k] += jacobian(k, j) * v[j];
        }
    }
    solve_gram(m, n, jacobian, &mut y);
    for j in 0..n {
        let mut null_v = v[j];
        for k in 0..m {
            null_v -= jacobian(k, j) * y[k];
        }
        tau[j] -= null_v * gain;
    }
}

/// Adds `scale` · K_N N(q) to `out` (n × n) for the task Jacobian `task_jacobian` (m × n),
/// column by column (N e_j = e_j − Jᵀ G⁻¹ J e_j); nothing with K_N = 0.
pub(crate) fn add_null_space_gain(
    params: &ControllerParams,
    task_jacobian: &DMatrix<f64>,
    scale: f64,
    out: &mut DMatrix<f64>,
) {
    let gain = scale * params.null_space_damping;
    if gain == 0.0 {
        return;
    }
    let (m, n) = task_jacobian.shape();
    let jacobian = |k: usize, j: usize| task_jacobian[(k, j)];
    for j in 0..n {
        let mut y = [0.0; 3];
        for k in 0..m {
            y[k] = task_jacobian[(k, j)];
        }
        solve_gram(m, n, jacobian, &mut y);
        for i in 0..n {
            let mut entry = if i == j { 1.0 } else { 0.0 };
            for k in 0..m {
                entry -= task_jacobian[(k, i)] * y[k];
            }
            out[(i, j)] += gain * entry;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{forward_kinematics, tool_jacobian};
    use crate::robots::paper_slave;

    fn projector(params: &ControllerParams, q: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
        let model = paper_slave();
        let mut data = RobotData::<f64>::new(&model);
        forward_kinematics(&model, &mut data, q);
        tool_jacobian(&model, &mut data);
        let m = params.task_dim();
        let jac = DMatrix::from_fn(m, 3, |k, j| data.jacobian[(params.task_axes[k], j)]);
        let mut n = DMatrix::zeros(3, 3);
        add_null_space_gain(params, &jac, 1.0, &mut n);
        (n, jac)
    }

    #[test]
    fn the_projector_is_the_damped_pseudo_inverses_and_the_torque_takes_power() {
        for axes in [vec![0, 1], vec![1]] {
            let m = axes.len();
            let params = ControllerParams {
                task_axes: axes,
                kp: vec![1000.0; m],
                kd: vec![70.0; m],
                ki: vec![50.0; m],
                master_offset: vec![0.0; m],
                null_space_damping: 1.0,
                ..ControllerParams::paper(3)
            };
            let (n, jac) = projector(&params, &[0.3, 0.9, -1.1]);
            // Against nalgebra's inverse of G = J Jᵀ + ε² I.
            let eps2 = NULL_SPACE_REGULARIZATION * NULL_SPACE_REGULARIZATION;
            let gram_inverse = (&jac * jac.transpose() + DMatrix::identity(m, m) * eps2)
                .try_inverse()
                .unwrap();
            let reference = DMatrix::identity(3, 3) - jac.transpose() * &gram_inverse * &jac;
            assert!((&n - &reference).amax() < 1e-12, "N = {n} vs {reference}");
            assert!((&n - n.transpose()).amax() < 1e-12, "N is not symmetric");
            // J N = ε² G⁻¹ J exactly: the task sees only the regularization's share.
            let leak = &jac * &n - &gram_inverse * &jac * eps2;
            assert!(leak.amax() < 1e-12, "J N = {}", &jac * &n);
            // Eigenvalues 1 on the kernel of J (n − m of them), ε² / (σ² + ε²) on its rows.
            let expected: f64 = (3 - m) as f64
                + jac
                    .singular_values()
                    .iter()
                    .map(|s| eps2 / (s * s + eps2))
                    .sum::<f64>();
            assert!((n.trace() - expected).abs() < 1e-12, "trace {}", n.trace());
            // And the torque is −K_N N q̇.
            let model = paper_slave();
            let mut data = RobotData::<f64>::new(&model);
            let q = [0.3, 0.9, -1.1];
            forward_kinematics(&model, &mut data, &q);
            tool_jacobian(&model, &mut data);
            let v = [0.7, -0.2, 0.4];
            let mut tau = [0.0; 3];
            add_null_space_damping(&params, &data, &v, &mut tau);
            let expected = -(&n * nalgebra::DVector::from_row_slice(&v));
            for j in 0..3 {
                assert!(
                    (tau[j] - expected[j]).abs() < 1e-12,
                    "{tau:?} vs {expected}"
                );
            }
            // Passive: q̇ᵀ τ_N ≤ 0.
            assert!(v.iter().zip(&tau).map(|(a, b)| a * b).sum::<f64>() <= 0.0);
        }
    }
}
