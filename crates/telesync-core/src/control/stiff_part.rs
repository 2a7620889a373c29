//! The stiff part L of the closed loop's A = ∂f/∂ξ, which the implicit–explicit sensitivity step
//! takes by the trapezoid rule (see [`super::sensitivity`]).
//!
//! L holds what acts on the fast modes: the PID through the Jacobian at fixed q, the joints'
//! viscous friction B and the null-space damping K_N N(q) of [`super::null_space`]:
//!
//! L_qq = −M⁻¹ Jᵀ K_P J, L_qv = −M⁻¹ (Jᵀ K_D J + B + K_N N), L_qi = M⁻¹ Jᵀ K_I,
//!
//! with J the task Jacobian (m × n) and K_P, K_D, K_I the diagonal gains on the task axes. The
//! products Jᵀ K J are formed entry by entry, (Jᵀ K J)_ij = Σ_k J_ki K_k J_kj; the three blocks
//! then go through M's Cholesky factor.

use nalgebra::DMatrix;

use super::control_law::Linearization;
use super::null_space::add_null_space_gain;
use super::ControllerParams;
use crate::cholesky;
use crate::lanes::F64x2;
use crate::RobotModel;

/// L into `stiff`'s blocks `dqdd_dq`, `dqdd_dv` and `dqdd_dqi` at the task Jacobian already in
/// `stiff.task_jacobian` (m × n), through the Cholesky factor `mass_cholesky` of M (n × n).
pub(super) fn stiff_part(
    model: &RobotModel,
    params: &ControllerParams,
    mass_cholesky: &DMatrix<f64>,
    stiff: &mut Linearization,
) {
    let n = model.dof();
    macro_rules! fixed {
        ($($size:literal)*) => {
            match (n, params.task_dim()) {
                $(
                    ($size, 1) => stiff_part_fixed::<$size, 1>(model, params, mass_cholesky, stiff),
                    ($size, 2) => stiff_part_fixed::<$size, 2>(model, params, mass_cholesky, stiff),
                    ($size, 3) => stiff_part_fixed::<$size, 3>(model, params, mass_cholesky, stiff),
                )*
                _ => {
                    stiff_blocks_general(model, params, stiff, n);
                    // The null-space damping's −K_N N at fixed q, beside the PID's −Jᵀ K_D J.
                    add_null_space_gain(params, &stiff.task_jacobian, -1.0, &mut stiff.dqdd_dv);
                    cholesky::solve_columns_in_place(mass_cholesky, &mut stiff.dqdd_dq);
                    cholesky::solve_columns_in_place(mass_cholesky, &mut stiff.dqdd_dv);
                    cholesky::solve_columns_in_place(mass_cholesky, &mut stiff.dqdd_dqi);
                }
            }
        };
    }
    fixed!(1 2 3 4 5 6 7);
}

/// [`stiff_part`] for n = N joints and m = M task axes known at compile time: the operations of
/// the run-time-size path in its order, the solves by M's factor without the dispatch on n.
#[inline(always)]
fn stiff_part_fixed<const N: usize, const M: usize>(
    model: &RobotModel,
    params: &ControllerParams,
    mass_cholesky: &DMatrix<f64>,
    stiff: &mut Linearization,
) {
    stiff_blocks::<N, M>(model, params, stiff);
    add_null_space_gain(params, &stiff.task_jacobian, -1.0, &mut stiff.dqdd_dv);
    let l = mass_cholesky.as_slice();
    assert_eq!(l.len(), N * N, "M's factor of the chain's size");
    let (l_qq, l_qv) = (stiff.dqdd_dq.as_mut_slice(), stiff.dqdd_dv.as_mut_slice());
    // An odd N leaves a column of each block after their pairs: those two make a pair too.
    let paired = N - N % 2;
    cholesky::solve_columns_fixed::<N>(l, &mut l_qq[..N * paired]);
    cholesky::solve_columns_fixed::<N>(l, &mut l_qv[..N * paired]);
    if N % 2 == 1 {
        let last = N * paired;
        cholesky::solve_two_columns_fixed::<N>(l, &mut l_qq[last..], &mut l_qv[last..]);
    }
    cholesky::solve_columns_fixed::<N>(l, stiff.dqdd_dqi.as_mut_slice());
}

/// −Jᵀ K_P J, −(Jᵀ K_D J + B) and Jᵀ K_I (before M⁻¹) into `stiff`, for n = N joints and m = M
/// task axes known at compile time: J's columns and the gains copied onto the stack, every loop
/// with its bounds at compile time, the operations of [`stiff_blocks_general`] in its order. On
/// the column-major storage, entry (i, j) of an n-row block is at i + j n.
#[inline(always)]
fn stiff_blocks<const N: usize, const M: usize>(
    model: &RobotModel,
    params: &ControllerParams,
    stiff: &mut Linearization,
) {
    let gains = |gains: &[f64]| {
        let mut out = [0.0; M];
        out.copy_from_slice(&gains[..M]);
        out
    };
    let (kp, kd, ki) = (gains(&params.kp), gains(&params.kd), gains(&params.ki));
    let jac = &stiff.task_jacobian.as_slice()[..M * N];
    let mut columns = [[0.0; M]; N];
    let mut damping = [0.0; N];
    for j in 0..N {
        columns[j].copy_from_slice(&jac[j * M..(j + 1) * M]);
        damping[j] = model.joints[j].damping;
    }
    let l_qq = &mut stiff.dqdd_dq.as_mut_slice()[..N * N];
    let l_qv = &mut stiff.dqdd_dv.as_mut_slice()[..N * N];
    // (K_P, K_D) on each axis as the two lanes of one instruction: the sums of Jᵀ K_P J and
    // Jᵀ K_D J side by side, each lane the scalar operations in their order.
    let gains: [F64x2; M] = std::array::from_fn(|k| F64x2::new(kp[k], kd[k]));
    for j in 0..N {
        for i in 0..N {
            let mut sums = F64x2::splat(0.0);
            for k in 0..M {
                let term = F64x2::splat(columns[i][k]).mul(gains[k]);
                sums = sums.add(term.mul(F64x2::splat(columns[j][k])));
            }
            let [p, mut d] = sums.lanes();
            if i == j {
                d += damping[i];
            }
            l_qq[i + j * N] = -p;
            l_qv[i + j * N] = -d;
        }
    }
    let l_qi = &mut stiff.dqdd_dqi.as_mut_slice()[..N * M];
    for k in 0..M {
        for i in 0..N {
            l_qi[i + k * N] = columns[i][k] * ki[k];
        }
    }
}

/// The blocks of [`stiff_blocks`] with n and m read at run time.
fn stiff_blocks_general(
    model: &RobotModel,
    params: &ControllerParams,
    stiff: &mut Linearization,
    n: usize,
) {
    let m = params.task_dim();
    // J's column i at i m.
    let jac = stiff.task_jacobian.as_slice();
    let (kp, kd, ki) = (&params.kp, &params.kd, &params.ki);
    let (l_qq, l_qv) = (stiff.dqdd_dq.as_mut_slice(), stiff.dqdd_dv.as_mut_slice());
    for j in 0..n {
        let jac_j = &jac[j * m..(j + 1) * m];
        for i in 0..n {
            let jac_i = &jac[i * m..(i + 1) * m];
            let (mut p, mut d) = (0.0, 0.0);
            for k in 0..m {
                p += jac_i[k] * kp[k] * jac_j[k];
                d += jac_i[k] * kd[k] * jac_j[k];
            }
            if i == j {
                d += model.joints[i].damping;
            }
            l_qq[i + j * n] = -p;
            l_qv[i + j * n] = -d;
        }
    }
    let l_qi = stiff.dqdd_dqi.as_mut_slice();
    for k in 0..m {
        for i in 0..n {
            l_qi[i + k * n] = jac[k + i * m] * ki[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planar::uniform_chain;

    /// The Cholesky factor of a symmetric positive-definite n × n matrix Bᵀ B + I (B fixed,
    /// pseudo-random), standing for M's.
    fn mass_factor(n: usize) -> DMatrix<f64> {
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 13 + n) % 11) as f64 / 5.0 - 1.0);
        let mut factor = DMatrix::zeros(n, n);
        cholesky::factor(&(b.transpose() * &b + DMatrix::identity(n, n)), &mut factor).unwrap();
        factor
    }

    /// The fixed sizes give the run-time-size blocks, for every size they cover and every number
    /// of task axes, at a Jacobian and gains with no zero entry (through the dispatch of
    /// [`stiff_part`]; the run-time side solves each column alone, as `cholesky::solve_in_place`
    /// does, where the fixed sizes solve them in pairs, across blocks for an odd n).
    #[test]
    fn fixed_sizes_give_the_run_time_size_blocks() {
        for n in 1..=cholesky::FIXED_MAX {
            let model = uniform_chain(n);
            let factor = mass_factor(n);
            let solve_each_column = |x: &mut DMatrix<f64>| {
                for j in 0..x.ncols() {
                    let mut column = x.column(j).clone_owned();
                    cholesky::solve_in_place(&factor, &mut column);
                    x.set_column(j, &column);
                }
            };
            for m in 1..=3 {
                let mut params = ControllerParams::paper(n);
                params.task_axes = (0..m).collect();
                params.kp = (0..m).map(|k| 900.0 + 40.0 * k as f64).collect();
                params.kd = (0..m).map(|k| 60.0 - 3.0 * k as f64).collect();
                params.ki = (0..m).map(|k| 45.0 + 5.0 * k as f64).collect();
                let mut fixed = Linearization::new(n, m);
                fixed.task_jacobian =
                    DMatrix::from_fn(m, n, |k, j| 0.3 - 0.07 * (k * n + j) as f64 + 0.011);
                let mut general = fixed.clone();
                stiff_part(&model, &params, &factor, &mut fixed);
                stiff_blocks_general(&model, &params, &mut general, n);
                add_null_space_gain(&params, &general.task_jacobian, -1.0, &mut general.dqdd_dv);
                solve_each_column(&mut general.dqdd_dq);
                solve_each_column(&mut general.dqdd_dv);
                solve_each_column(&mut general.dqdd_dqi);
                assert!(fixed.dqdd_dq.amax() > 0.0 && fixed.dqdd_dqi.amax() > 0.0);
                assert_eq!(fixed.dqdd_dq, general.dqdd_dq, "L_qq, n = {n}, m = {m}");
                assert_eq!(fixed.dqdd_dv, general.dqdd_dv, "L_qv, n = {n}, m = {m}");
                assert_eq!(fixed.dqdd_dqi, general.dqdd_dqi, "L_qi, n = {n}, m = {m}");
            }
        }
    }
}
