//! Joint damping in the task's null space, τ_N = −K_N N(q) q̇, generic over the scalar.
//!
//! On a redundant slave (n > m) the motions that leave the tool still, the null space of the
//! task Jacobian J (m × n), are held by nothing but the joints' friction, and the optimal term
//! drives exactly these motions. With the damped pseudo-inverse J⁺ = Jᵀ G⁻¹, G = J Jᵀ + ε² I
//! (m × m, ε = [`NULL_SPACE_REGULARIZATION`]),
//!
//!   N(q) = I − J⁺ J = I − Jᵀ (J Jᵀ + ε² I)⁻¹ J,   τ_N = −K_N N(q) q̇,
//!
//! K_N = [`super::ControllerParams::null_space_damping`] (N·m·s/rad; 0, the paper's law, by
//! default). N is symmetric with eigenvalues in (0, 1], so q̇ᵀ τ_N ≤ 0: the term only removes
//! energy, at any pose. Held over the period T, it is stable for K_N < 2 λ_min(M) / T. τ_N is
//! part of τ_c of the closed loop (differentiated with it by the dual-number passes), and its
//! linear part −M⁻¹ K_N N joins the stiff part of the implicit–explicit sensitivity step.
//! Why this projector and how the gain was chosen: docs/decisions.md, *Null-space damping*.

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
