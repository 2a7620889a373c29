//! The stiff part L of the closed loop's A = ∂f/∂ξ, which the implicit–explicit sensitivity step
//! takes by the trapezoid rule (see [`super::sensitivity`]).
//!
//! L holds what acts on the fast modes: the PID through the Jacobian at fixed q, the joints'
//! viscous friction B and the null-space damping K_N N(q) of [`super::null_space`]:
//!
//! L_qq = −M⁻¹ Jᵀ K_P J, L_qv = −M⁻¹ (Jᵀ K_D J + B + K_N N), L_qi = M⁻¹ Jᵀ K_I,
//!
//! with J the task Jacobian (m × n) and K_P, K_D, K_I the diagonal gains on the task axes. The
//! products Jᵀ K J are formed entry by entry, (Jᵀ K J)_ij = Σ_k J_ki K_k J_kj, those of K_P and
//! K_D side by side in the two lanes of one vector instruction; the three blocks then go through
//! M's Cholesky factor, their columns two at a time. One body serves every n and m
//! ([`crate::size`]), dispatched on once in [`stiff_part`].

use nalgebra::DMatrix;

use super::control_law::Linearization;
use super::null_space::add_null_space_gain;
use super::ControllerParams;
use crate::cholesky;
use crate::lanes::F64x2;
use crate::size::{self, with_sizes, Dim, Size};
use crate::RobotModel;

/// L into `stiff`'s blocks `dqdd_dq`, `dqdd_dv` and `dqdd_dqi` at the task Jacobian already in
/// `stiff.task_jacobian` (m × n), through the Cholesky factor `mass_cholesky` of M (n × n).
pub(super) fn stiff_part(
    model: &RobotModel,
    params: &ControllerParams,
    mass_cholesky: &DMatrix<f64>,
    stiff: &mut Linearization,
) {
    with_sizes!(model.dof(), params.task_dim(), |n, m| {
        stiff_part_sized(n, m, model, params, mass_cholesky, stiff)
    })
}

/// [`stiff_part`] for n joints and m task axes.
#[inline(always)]
fn stiff_part_sized<N: Size, M: Size>(
    n: N,
    m: M,
    model: &RobotModel,
    params: &ControllerParams,
    mass_cholesky: &DMatrix<f64>,
    stiff: &mut Linearization,
) {
    let mut columns = size::block::<M, N>();
    let jac = size::staged::<M, N>(&mut columns, stiff.task_jacobian.as_slice());
    let (l_qq, l_qv) = (stiff.dqdd_dq.as_mut_slice(), stiff.dqdd_dv.as_mut_slice());
    stiff_blocks(
        n,
        m,
        model,
        params,
        jac,
        l_qq,
        l_qv,
        stiff.dqdd_dqi.as_mut_slice(),
    );
    // The null-space damping's −K_N N at fixed q, beside the PID's −Jᵀ K_D J.
    add_null_space_gain(params, &stiff.task_jacobian, -1.0, &mut stiff.dqdd_dv);
    let rows = n.value();
    let l = mass_cholesky.as_slice();
    assert_eq!(l.len(), rows * rows, "M's factor of the chain's size");
    if rows == 0 {
        return;
    }
    let (l_qq, l_qv) = (stiff.dqdd_dq.as_mut_slice(), stiff.dqdd_dv.as_mut_slice());
    // An odd n leaves a column of each block after their pairs: those two make a pair too.
    let paired = rows - rows % 2;
    cholesky::solve_columns(n, l, &mut l_qq[..rows * paired]);
    cholesky::solve_columns(n, l, &mut l_qv[..rows * paired]);
    if rows % 2 == 1 {
        let last = rows * paired;
        cholesky::solve_two_columns(n, l, &mut l_qq[last..], &mut l_qv[last..]);
    }
    cholesky::solve_columns(n, l, stiff.dqdd_dqi.as_mut_slice());
}

/// −Jᵀ K_P J into `l_qq`, −(Jᵀ K_D J + B) into `l_qv` (n × n each) and Jᵀ K_I into `l_qi`
/// (n × m), before M⁻¹, from J (`jac`, m × n). On the column-major storage, entry (i, j) of an
/// n-row block is at i + j n.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn stiff_blocks<N: Dim, M: Dim>(
    n: N,
    m: M,
    model: &RobotModel,
    params: &ControllerParams,
    jac: &[f64],
    l_qq: &mut [f64],
    l_qv: &mut [f64],
    l_qi: &mut [f64],
) {
    let (n, m) = (n.value(), m.value());
    let (kp, kd, ki) = (&params.kp[..m], &params.kd[..m], &params.ki[..m]);
    let (jac, joints) = (&jac[..m * n], &model.joints[..n]);
    let (l_qq, l_qv, l_qi) = (&mut l_qq[..n * n], &mut l_qv[..n * n], &mut l_qi[..n * m]);
    for j in 0..n {
        let jac_j = &jac[j * m..(j + 1) * m];
        for i in 0..n {
            let jac_i = &jac[i * m..(i + 1) * m];
            // (K_P, K_D) on each axis as the two lanes of one instruction.
            let mut sums = F64x2::splat(0.0);
            for k in 0..m {
                let term = F64x2::splat(jac_i[k]).mul(F64x2::new(kp[k], kd[k]));
                sums = sums.add(term.mul(F64x2::splat(jac_j[k])));
            }
            let [p, mut d] = sums.lanes();
            if i == j {
                d += joints[i].damping;
            }
            l_qq[i + j * n] = -p;
            l_qv[i + j * n] = -d;
        }
    }
    for k in 0..m {
        for i in 0..n {
            l_qi[i + k * n] = jac[k + i * m] * ki[k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robots::uniform_chain;

    /// The Cholesky factor of a symmetric positive-definite n × n matrix Bᵀ B + I (B fixed,
    /// pseudo-random), standing for M's.
    fn mass_factor(n: usize) -> DMatrix<f64> {
        let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 13 + n) % 11) as f64 / 5.0 - 1.0);
        let mut factor = DMatrix::zeros(n, n);
        cholesky::factor(&(b.transpose() * &b + DMatrix::identity(n, n)), &mut factor).unwrap();
        factor
    }

    /// L is −M⁻¹ Jᵀ K_P J, −M⁻¹ (Jᵀ K_D J + B + K_N N) and M⁻¹ Jᵀ K_I as nalgebra's products
    /// and one-column solves form them, to rounding, for every n and number of task axes, at a
    /// Jacobian and gains with no zero entry; and the sizes known at compile time give the
    /// numbers of the same body at the sizes read at run time, bit for bit.
    #[test]
    fn the_blocks_are_the_products_and_the_sizes_do_not_change_them() {
        for n in 1..=cholesky::FIXED_MAX + 2 {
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
                let mut lin = Linearization::new(n, m);
                lin.task_jacobian =
                    DMatrix::from_fn(m, n, |k, j| 0.3 - 0.07 * (k * n + j) as f64 + 0.011);
                let mut run_time = lin.clone();
                stiff_part(&model, &params, &factor, &mut lin);
                let (dn, dm) = (size::Dyn(n), size::Dyn(m));
                stiff_part_sized(dn, dm, &model, &params, &factor, &mut run_time);
                let jac = &lin.task_jacobian;
                let gain =
                    |k: &[f64]| DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(k));
                let damping =
                    DMatrix::from_fn(
                        n,
                        n,
                        |i, j| if i == j { model.joints[i].damping } else { 0.0 },
                    );
                let mut l_qq = -(jac.transpose() * gain(&params.kp) * jac);
                let mut l_qv = -(jac.transpose() * gain(&params.kd) * jac + damping);
                add_null_space_gain(&params, jac, -1.0, &mut l_qv);
                let mut l_qi = jac.transpose() * gain(&params.ki);
                solve_each_column(&mut l_qq);
                solve_each_column(&mut l_qv);
                solve_each_column(&mut l_qi);
                assert!(lin.dqdd_dq.amax() > 0.0 && lin.dqdd_dqi.amax() > 0.0);
                let close = |a: &DMatrix<f64>, b: &DMatrix<f64>| (a - b).amax() <= 1e-12 * b.amax();
                assert!(close(&lin.dqdd_dq, &l_qq), "L_qq, n = {n}, m = {m}");
                assert!(close(&lin.dqdd_dv, &l_qv), "L_qv, n = {n}, m = {m}");
                assert!(close(&lin.dqdd_dqi, &l_qi), "L_qi, n = {n}, m = {m}");
                assert_eq!(lin.dqdd_dq, run_time.dqdd_dq, "L_qq, n = {n}, m = {m}");
                assert_eq!(lin.dqdd_dv, run_time.dqdd_dv, "L_qv, n = {n}, m = {m}");
                assert_eq!(lin.dqdd_dqi, run_time.dqdd_dqi, "L_qi, n = {n}, m = {m}");
            }
        }
    }
}
