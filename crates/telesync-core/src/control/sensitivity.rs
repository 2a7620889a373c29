//! On-line integration of the sensitivity equation (13), Ṡ = A S + B, S = ∂ξ/∂τ_O.
//!
//! The equation is stiff: it inherits the closed loop's fastest mode (|λ| ≈ 385 rad/s for the
//! paper's slave with rotor inertia, |λ| dt ≈ 0.8 at 2 ms) beside a slow null-space mode. Two
//! A-stable steps are offered, both with A and B frozen at the measured state over the step:
//! [`SensitivityIntegrator::step_implicit_explicit`] (the default: trapezoid on the stiff
//! PID-and-friction part, explicit on the rest) and [`SensitivityIntegrator::step_trapezoid`],
//! the implicit trapezoid rule on the whole equation, second order:
//!
//! (I − h/2 A) S⁺ = (I + h/2 A) S + h B.
//!
//! A's structure ([[0, I, 0], [A_qq, A_qv, A_qi], [−J, 0, 0]], B = [0; M⁻¹; 0]) reduces the
//! (2n + m)-square solve to one n × n solve for the velocity rows:
//!
//! (I − h/2 A_qv − h²/4 A_qq + h³/8 A_qi J) S_v⁺ = R_v + h/2 A_qq R_q + h/2 A_qi (R_I − h/2 J R_q),
//! S_q⁺ = R_q + h/2 S_v⁺, S_I⁺ = R_I − h/2 J S_q⁺,
//!
//! with R = (I + h/2 A) S + h B split into rows R_q, R_v, R_I.

use nalgebra::DMatrix;

use super::control_law::Linearization;

/// The blocks of A that the implicit solve of a step reads: ∂q̈/∂q, ∂q̈/∂q̇, ∂q̈/∂q_I and J
/// (the position and integral rows of A are [0, I, 0] and [−J, 0, 0]). For the trapezoid they
/// are A's own; for the implicit–explicit step, those of the stiff part L (where B's block is
/// not needed: B enters through the explicit rate).
#[derive(Debug, Clone, Copy)]
pub struct StiffPart<'a> {
    /// ∂q̈/∂q (n × n).
    pub dqdd_dq: &'a DMatrix<f64>,
    /// ∂q̈/∂q̇ (n × n).
    pub dqdd_dv: &'a DMatrix<f64>,
    /// ∂q̈/∂q_I (n × m).
    pub dqdd_dqi: &'a DMatrix<f64>,
    /// Task Jacobian J (m × n).
    pub task_jacobian: &'a DMatrix<f64>,
}

impl<'a> From<&'a Linearization> for StiffPart<'a> {
    /// The blocks of a linearization (A's, or the stiff part L the closed loop stores in one);
    /// its B block ∂q̈/∂τ_O is not read.
    fn from(lin: &'a Linearization) -> Self {
        Self {
            dqdd_dq: &lin.dqdd_dq,
            dqdd_dv: &lin.dqdd_dv,
            dqdd_dqi: &lin.dqdd_dqi,
            task_jacobian: &lin.task_jacobian,
        }
    }
}
use super::linalg::{gemm_acc, solve_in_place};

/// S = ∂ξ/∂τ_O ((2n + m) × n) and the scratch its step needs.
#[derive(Debug, Clone)]
pub struct SensitivityIntegrator {
    /// The sensitivities: rows 0..n ∂q/∂τ_O, n..2n ∂q̇/∂τ_O, 2n.. ∂q_I/∂τ_O.
    pub s: DMatrix<f64>,
    n: usize,
    m: usize,
    r_q: DMatrix<f64>,
    r_v: DMatrix<f64>,
    r_i: DMatrix<f64>,
    lhs: DMatrix<f64>,
    tmp_mn: DMatrix<f64>,
}

impl SensitivityIntegrator {
    /// S(0) = 0 for n joints and m task axes.
    pub fn new(n: usize, m: usize) -> Self {
        Self {
            s: DMatrix::zeros(2 * n + m, n),
            n,
            m,
            r_q: DMatrix::zeros(n, n),
            r_v: DMatrix::zeros(n, n),
            r_i: DMatrix::zeros(m, n),
            lhs: DMatrix::zeros(n, n),
            tmp_mn: DMatrix::zeros(m, n),
        }
    }

    /// Resets S to zero.
    pub fn reset(&mut self) {
        self.s.fill(0.0);
    }

    /// Largest |S| entry (NaN entries are skipped, as by `f64::max`).
    pub fn max_abs(&self) -> f64 {
        max_abs(self.s.as_slice())
    }

    /// Whether every entry of S is finite.
    pub fn is_finite(&self) -> bool {
        all_finite(self.s.as_slice())
    }

    /// Advances S by one implicit-trapezoid step of `h` seconds with A and B from `lin`. Fails
    /// if the step matrix is singular (S is then left unchanged).
    pub fn step_trapezoid(&mut self, lin: &Linearization, h: f64) -> Result<(), usize> {
        self.trapezoid_rhs(lin, h);
        self.solve(lin.into(), h)
    }

    /// R_v of the implicit-trapezoid step into `self.r_v`.
    fn trapezoid_rhs(&mut self, lin: &Linearization, h: f64) {
        let (n, m) = (self.n, self.m);
        let half = 0.5 * h;
        let s_q = self.s.rows(0, n);
        let s_v = self.s.rows(n, n);
        let s_i = self.s.rows(2 * n, m);
        // R_v = S_v + h/2 (A_qq S_q + A_qv S_v + A_qi S_I) + h M⁻¹
        self.r_v.copy_from(&s_v);
        gemm_acc(
            self.r_v.as_view_mut(),
            half,
            lin.dqdd_dq.as_view(),
            s_q.as_view(),
        );
        gemm_acc(
            self.r_v.as_view_mut(),
            half,
            lin.dqdd_dv.as_view(),
            s_v.as_view(),
        );
        gemm_acc(
            self.r_v.as_view_mut(),
            half,
            lin.dqdd_dqi.as_view(),
            s_i.as_view(),
        );
        self.r_v.zip_apply(&lin.dqdd_dtau, |r, w| *r += h * w);
    }

    /// Advances S by one implicit–explicit step: the stiff linear part L (the PID acting through
    /// the Jacobian, and friction; blocks in `stiff`) by the trapezoid rule, the rest explicitly.
    /// `rate_v` holds the velocity rows of the exact Ṡ = A S + B at the current S:
    ///
    /// (I − h/2 L) S⁺ = S + h Ṡ − h/2 L S.
    ///
    /// The position and integral rows of A belong to L entirely, so only the velocity rows carry
    /// an explicit part: gravity, Coriolis and the Jacobian's own variation, which are slow next
    /// to the PID's modes.
    pub fn step_implicit_explicit(
        &mut self,
        stiff: &StiffPart,
        rate_v: &DMatrix<f64>,
        h: f64,
    ) -> Result<(), usize> {
        let n = self.n;
        macro_rules! fixed {
            ($($size:literal)*) => {
                match (n, self.m) {
                    $(
                        ($size, 1) => return fixed::step_implicit_explicit::<$size, 1>(self, stiff, rate_v, h),
                        ($size, 2) => return fixed::step_implicit_explicit::<$size, 2>(self, stiff, rate_v, h),
                        ($size, 3) => return fixed::step_implicit_explicit::<$size, 3>(self, stiff, rate_v, h),
                    )*
                    _ => {}
                }
            };
        }
        fixed!(1 2 3 4 5 6 7);
        self.step_implicit_explicit_general(stiff, rate_v, h)
    }

    /// [`SensitivityIntegrator::step_implicit_explicit`] with the size read at run time.
    fn step_implicit_explicit_general(
        &mut self,
        stiff: &StiffPart,
        rate_v: &DMatrix<f64>,
        h: f64,
    ) -> Result<(), usize> {
        let (n, m) = (self.n, self.m);
        let half = 0.5 * h;
        let s_q = self.s.rows(0, n);
        let s_v = self.s.rows(n, n);
        let s_i = self.s.rows(2 * n, m);
        // R_v = S_v + h Ṡ_v − h/2 (L_qq S_q + L_qv S_v + L_qi S_I)
        self.r_v.copy_from(&s_v);
        self.r_v.zip_apply(rate_v, |r, d| *r += h * d);
        gemm_acc(
            self.r_v.as_view_mut(),
            -half,
            stiff.dqdd_dq.as_view(),
            s_q.as_view(),
        );
        gemm_acc(
            self.r_v.as_view_mut(),
            -half,
            stiff.dqdd_dv.as_view(),
            s_v.as_view(),
        );
        gemm_acc(
            self.r_v.as_view_mut(),
            -half,
            stiff.dqdd_dqi.as_view(),
            s_i.as_view(),
        );
        self.solve_general(*stiff, h)
    }

    /// Solves (I − h/2 A) S⁺ = R for A with the blocks of `lin`, `self.r_v` holding R_v on
    /// entry; R_q = S_q + h/2 S_v and R_I = S_I − h/2 J S_q are formed here.
    fn solve(&mut self, lin: StiffPart, h: f64) -> Result<(), usize> {
        let n = self.n;
        macro_rules! fixed {
            ($($size:literal)*) => {
                match (n, self.m) {
                    $(
                        ($size, 1) => return fixed::solve::<$size, 1>(self, &lin, h),
                        ($size, 2) => return fixed::solve::<$size, 2>(self, &lin, h),
                        ($size, 3) => return fixed::solve::<$size, 3>(self, &lin, h),
                    )*
                    _ => {}
                }
            };
        }
        fixed!(1 2 3 4 5 6 7);
        self.solve_general(lin, h)
    }

    /// [`SensitivityIntegrator::solve`] with the size read at run time.
    fn solve_general(&mut self, lin: StiffPart, h: f64) -> Result<(), usize> {
        let (n, m) = (self.n, self.m);
        let half = 0.5 * h;
        let s_q = self.s.rows(0, n);
        let s_v = self.s.rows(n, n);
        let s_i = self.s.rows(2 * n, m);
        // R_q = S_q + h/2 S_v
        self.r_q.copy_from(&s_q);
        self.r_q.zip_apply(&s_v, |r, sv| *r += half * sv);
        // R_I = S_I − h/2 J S_q
        self.r_i.copy_from(&s_i);
        gemm_acc(
            self.r_i.as_view_mut(),
            -half,
            lin.task_jacobian.as_view(),
            s_q.as_view(),
        );
        // Left side: I − h/2 A_qv − h²/4 A_qq + h³/8 A_qi J.
        self.lhs.fill_with_identity();
        self.lhs.zip_apply(lin.dqdd_dv, |l, a| *l -= half * a);
        self.lhs
            .zip_apply(lin.dqdd_dq, |l, a| *l -= half * half * a);
        gemm_acc(
            self.lhs.as_view_mut(),
            half * half * half,
            lin.dqdd_dqi.as_view(),
            lin.task_jacobian.as_view(),
        );
        // Right side, built in r_v: + h/2 A_qq R_q + h/2 A_qi (R_I − h/2 J R_q).
        gemm_acc(
            self.r_v.as_view_mut(),
            half,
            lin.dqdd_dq.as_view(),
            self.r_q.as_view(),
        );
        self.tmp_mn.copy_from(&self.r_i);
        gemm_acc(
            self.tmp_mn.as_view_mut(),
            -half,
            lin.task_jacobian.as_view(),
            self.r_q.as_view(),
        );
        gemm_acc(
            self.r_v.as_view_mut(),
            half,
            lin.dqdd_dqi.as_view(),
            self.tmp_mn.as_view(),
        );
        solve_in_place(&mut self.lhs, &mut self.r_v)?;
        // Back-substitution into S.
        let (mut rows_q, mut rest) = self.s.rows_range_pair_mut(0..n, n..2 * n + m);
        rows_q.copy_from(&self.r_q);
        rows_q.zip_apply(&self.r_v, |s, sv| *s += half * sv);
        rest.rows_mut(0, n).copy_from(&self.r_v);
        let mut rows_i = rest.rows_mut(n, m);
        rows_i.copy_from(&self.r_i);
        gemm_acc(
            rows_i.as_view_mut(),
            -half,
            lin.task_jacobian.as_view(),
            rows_q.as_view(),
        );
        Ok(())
    }

    /// Scales S so that its largest entry is at most `limit`; returns whether it had to.
    pub fn clamp(&mut self, limit: f64) -> bool {
        let max = self.max_abs();
        if max > limit {
            self.scale(limit / max);
            true
        } else {
            false
        }
    }

    /// S ← factor · S, on the contiguous storage: the products of `self.s *= factor` without
    /// its walk by columns.
    pub fn scale(&mut self, factor: f64) {
        for s in self.s.as_mut_slice() {
            *s *= factor;
        }
    }
}

/// Lanes of the passes over S in [`max_abs`] and [`all_finite`]: independent accumulators, each
/// a branch-free update that the compiler packs into vector instructions.
const LANES: usize = 4;

/// Largest |x| over `x`, NaN entries skipped, 0 for none. On the contiguous storage (nalgebra's
/// `amax` walks a strided iterator, several times slower at these sizes), in [`LANES`]
/// accumulators: the maximum of a set does not depend on the order it is taken in (the |x| are
/// never −0), so the lanes give the value a single pass gives.
fn max_abs(x: &[f64]) -> f64 {
    // `if a > max { a } else { max }` skips a NaN `a` and compiles to one `maxpd` per lane pair.
    let greater = |max: f64, a: f64| if a > max { a } else { max };
    let mut lanes = [0.0; LANES];
    let chunks = x.chunks_exact(LANES);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (lane, s) in lanes.iter_mut().zip(chunk) {
            *lane = greater(*lane, s.abs());
        }
    }
    let mut max = lanes.into_iter().fold(0.0, greater);
    for s in rest {
        max = greater(max, s.abs());
    }
    max
}

/// Whether every entry of `x` is finite, in [`LANES`] accumulators without a branch: x · 0 is
/// ±0 for a finite x and NaN for ±∞ and NaN, and a sum of such terms is 0 exactly when every
/// term is.
fn all_finite(x: &[f64]) -> bool {
    let mut lanes = [0.0; LANES];
    let chunks = x.chunks_exact(LANES);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (lane, s) in lanes.iter_mut().zip(chunk) {
            *lane += s * 0.0;
        }
    }
    let mut sum = lanes.iter().sum::<f64>();
    for s in rest {
        sum += s * 0.0;
    }
    sum == 0.0
}

/// The step for chains of up to [`crate::cholesky::FIXED_MAX`] joints with the sizes N = n and
/// M = m (1 to 3 task axes) known at compile time: S's blocks and the stiff part copied into
/// arrays on the stack, without DMatrix views, strided iterators and index checks, which at
/// n = 3 cost more than the arithmetic, and every loop without a branch. The products are those
/// of the run-time-size step in its order, which skips the terms whose factor of B is zero: a
/// skipped term is an exact zero (for finite entries), so both give the same S (equal entries;
/// a zero may differ in sign).
mod fixed {
    use nalgebra::DMatrix;

    use super::{SensitivityIntegrator, StiffPart};
    use crate::control::linalg::solve_fixed;
    use crate::lanes::F64x2;

    /// Column-major block: `a[j][i]` is entry (i, j).
    type Block<const R: usize, const C: usize> = [[f64; R]; C];

    /// Rows `row0..row0 + R`, columns `0..C` of the column-major `src` (leading dimension `ld`),
    /// its extent checked once.
    #[inline(always)]
    fn load<const R: usize, const C: usize>(src: &[f64], ld: usize, row0: usize) -> Block<R, C> {
        let src = &src[row0..row0 + (C - 1) * ld + R];
        let mut out = [[0.0; R]; C];
        for (j, column) in out.iter_mut().enumerate() {
            column.copy_from_slice(&src[j * ld..j * ld + R]);
        }
        out
    }

    /// The inverse of [`load`].
    #[inline(always)]
    fn store<const R: usize, const C: usize>(
        block: &Block<R, C>,
        dst: &mut [f64],
        ld: usize,
        row0: usize,
    ) {
        let dst = &mut dst[row0..row0 + (C - 1) * ld + R];
        for (j, column) in block.iter().enumerate() {
            dst[j * ld..j * ld + R].copy_from_slice(column);
        }
    }

    /// C ← C + α A B, in the order of [`crate::control::linalg::gemm_acc`] (by column of C,
    /// then by k), every term added (gemm_acc skips those with a zero entry of α B).
    #[inline(always)]
    fn gemm<const R: usize, const K: usize, const C: usize>(
        c: &mut Block<R, C>,
        alpha: f64,
        a: &Block<R, K>,
        b: &Block<K, C>,
    ) {
        for (cj, bj) in c.iter_mut().zip(b) {
            // α B's column, two entries at a time.
            let mut scaled = [0.0; K];
            for k in (0..K - 1).step_by(2) {
                [scaled[k], scaled[k + 1]] = F64x2::splat(alpha)
                    .mul(F64x2::new(bj[k], bj[k + 1]))
                    .lanes();
            }
            if K % 2 == 1 {
                scaled[K - 1] = alpha * bj[K - 1];
            }
            for k in 0..K {
                let bkj = scaled[k];
                let pair = F64x2::splat(bkj);
                // Rows two at a time in the lanes of one instruction, the last of an odd R alone.
                for i in (0..R - 1).step_by(2) {
                    let (ci, ai) = (
                        F64x2::new(cj[i], cj[i + 1]),
                        F64x2::new(a[k][i], a[k][i + 1]),
                    );
                    [cj[i], cj[i + 1]] = ci.add(ai.mul(pair)).lanes();
                }
                if R % 2 == 1 {
                    cj[R - 1] += a[k][R - 1] * bkj;
                }
            }
        }
    }

    /// y ← y ± α x entry by entry (`op` (y, α x) is y + α x or y − α x), two entries at a time
    /// in the lanes of one instruction on the contiguous storage, the last of an odd count alone.
    #[inline(always)]
    fn axpy<const R: usize, const C: usize>(
        y: &mut Block<R, C>,
        alpha: f64,
        x: &Block<R, C>,
        op: impl Fn(F64x2, F64x2) -> F64x2,
    ) {
        let (y, x) = (y.as_flattened_mut(), x.as_flattened());
        let a = F64x2::splat(alpha);
        for e in (0..R * C - 1).step_by(2) {
            let (ye, xe) = (F64x2::new(y[e], y[e + 1]), F64x2::new(x[e], x[e + 1]));
            [y[e], y[e + 1]] = op(ye, a.mul(xe)).lanes();
        }
        if R * C % 2 == 1 {
            let last = R * C - 1;
            [y[last], _] = op(F64x2::splat(y[last]), F64x2::splat(alpha * x[last])).lanes();
        }
    }

    /// S, the stiff blocks and J on the stack, for n = N and m = M.
    struct Blocks<const N: usize, const M: usize> {
        s_q: Block<N, N>,
        s_v: Block<N, N>,
        s_i: Block<M, N>,
        a_qq: Block<N, N>,
        a_qv: Block<N, N>,
        a_qi: Block<N, M>,
        jac: Block<M, N>,
    }

    impl<const N: usize, const M: usize> Blocks<N, M> {
        #[inline(always)]
        fn load(integrator: &SensitivityIntegrator, lin: &StiffPart) -> Self {
            let (s, ld) = (integrator.s.as_slice(), 2 * N + M);
            Self {
                s_q: load(s, ld, 0),
                s_v: load(s, ld, N),
                s_i: load(s, ld, 2 * N),
                a_qq: load(lin.dqdd_dq.as_slice(), N, 0),
                a_qv: load(lin.dqdd_dv.as_slice(), N, 0),
                a_qi: load(lin.dqdd_dqi.as_slice(), N, 0),
                jac: load(lin.task_jacobian.as_slice(), M, 0),
            }
        }
    }

    /// [`SensitivityIntegrator::step_implicit_explicit`] for n = N.
    #[inline(always)]
    pub(super) fn step_implicit_explicit<const N: usize, const M: usize>(
        integrator: &mut SensitivityIntegrator,
        stiff: &StiffPart,
        rate_v: &DMatrix<f64>,
        h: f64,
    ) -> Result<(), usize> {
        let half = 0.5 * h;
        let b = Blocks::<N, M>::load(integrator, stiff);
        let rate: Block<N, N> = load(rate_v.as_slice(), N, 0);
        // R_v = S_v + h Ṡ_v − h/2 (L_qq S_q + L_qv S_v + L_qi S_I)
        let mut r_v = b.s_v;
        axpy(&mut r_v, h, &rate, |y, t| y.add(t));
        gemm(&mut r_v, -half, &b.a_qq, &b.s_q);
        gemm(&mut r_v, -half, &b.a_qv, &b.s_v);
        gemm(&mut r_v, -half, &b.a_qi, &b.s_i);
        finish(integrator, &b, r_v, h)
    }

    /// The solve of [`SensitivityIntegrator`] for n = N, R_v in `integrator.r_v`.
    #[inline(always)]
    pub(super) fn solve<const N: usize, const M: usize>(
        integrator: &mut SensitivityIntegrator,
        lin: &StiffPart,
        h: f64,
    ) -> Result<(), usize> {
        let b = Blocks::<N, M>::load(integrator, lin);
        let r_v = load(integrator.r_v.as_slice(), N, 0);
        finish(integrator, &b, r_v, h)
    }

    /// (I − h/2 A) S⁺ = R from R_v, as the run-time-size solve; S is written only on success.
    #[inline(always)]
    fn finish<const N: usize, const M: usize>(
        integrator: &mut SensitivityIntegrator,
        b: &Blocks<N, M>,
        mut r_v: Block<N, N>,
        h: f64,
    ) -> Result<(), usize> {
        let half = 0.5 * h;
        // R_q = S_q + h/2 S_v, R_I = S_I − h/2 J S_q
        let mut r_q = b.s_q;
        axpy(&mut r_q, half, &b.s_v, |y, t| y.add(t));
        let mut r_i = b.s_i;
        gemm(&mut r_i, -half, &b.jac, &b.s_q);
        // Left side: I − h/2 A_qv − h²/4 A_qq + h³/8 A_qi J.
        let mut lhs = [[0.0; N]; N];
        for (j, column) in lhs.iter_mut().enumerate() {
            column[j] = 1.0;
        }
        axpy(&mut lhs, half, &b.a_qv, |y, t| y.sub(t));
        axpy(&mut lhs, half * half, &b.a_qq, |y, t| y.sub(t));
        gemm(&mut lhs, half * half * half, &b.a_qi, &b.jac);
        // Right side: + h/2 A_qq R_q + h/2 A_qi (R_I − h/2 J R_q).
        gemm(&mut r_v, half, &b.a_qq, &r_q);
        let mut tmp = r_i;
        gemm(&mut tmp, -half, &b.jac, &r_q);
        gemm(&mut r_v, half, &b.a_qi, &tmp);
        solve_fixed::<N>(lhs.as_flattened_mut(), r_v.as_flattened_mut(), N)?;
        // Back-substitution into S.
        let mut s_q = r_q;
        axpy(&mut s_q, half, &r_v, |y, t| y.add(t));
        let mut s_i = r_i;
        gemm(&mut s_i, -half, &b.jac, &s_q);
        let ld = 2 * N + M;
        let s = integrator.s.as_mut_slice();
        store(&s_q, s, ld, 0);
        store(&r_v, s, ld, N);
        store(&s_i, s, ld, 2 * N);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pseudo-random r × c matrix, entries in [−scale, scale].
    fn matrix(r: usize, c: usize, seed: usize, scale: f64) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |i, j| {
            let k = (i * 31 + j * 17 + seed * 7) % 23;
            scale * (k as f64 / 11.0 - 1.0)
        })
    }

    fn linearization(n: usize, m: usize, seed: usize) -> Linearization {
        let mut lin = Linearization::new(n, m);
        lin.dqdd_dq = matrix(n, n, seed, 400.0);
        lin.dqdd_dv = matrix(n, n, seed + 1, 40.0);
        lin.dqdd_dqi = matrix(n, m, seed + 2, 300.0);
        lin.dqdd_dtau = matrix(n, n, seed + 3, 30.0);
        lin.task_jacobian = matrix(m, n, seed + 4, 0.4);
        lin
    }

    /// The fixed-size steps are the run-time-size steps with n known: the same S, bit for bit,
    /// for every n the fixed sizes cover and every number of task axes, both schemes.
    #[test]
    fn fixed_sizes_give_the_run_time_size_steps_exactly() {
        for n in 1..=crate::cholesky::FIXED_MAX {
            for m in 1..=3 {
                let lin = linearization(n, m, n + m);
                let rate_v = matrix(n, n, n * m, 5.0);
                let mut start = SensitivityIntegrator::new(n, m);
                start.s = matrix(2 * n + m, n, 3 * n + m, 0.02);
                // A zero entry, as S = 0 has at the start: the skipped products must match too.
                start.s[(0, 0)] = 0.0;
                let (mut fixed, mut general) = (start.clone(), start.clone());
                fixed
                    .step_implicit_explicit(&(&lin).into(), &rate_v, 0.002)
                    .unwrap();
                general
                    .step_implicit_explicit_general(&(&lin).into(), &rate_v, 0.002)
                    .unwrap();
                assert_ne!(fixed.s, start.s, "n = {n}, m = {m}: the step moved S");
                assert_eq!(fixed.s, general.s, "implicit–explicit, n = {n}, m = {m}");
                let (mut fixed, mut general) = (start.clone(), start.clone());
                fixed.step_trapezoid(&lin, 0.002).unwrap();
                general.trapezoid_rhs(&lin, 0.002);
                general.solve_general((&lin).into(), 0.002).unwrap();
                assert_eq!(fixed.s, general.s, "trapezoid, n = {n}, m = {m}");
            }
        }
    }

    /// The passes over S in lanes are the single passes: the same maximum (NaN skipped) and the
    /// same finiteness, at every length and with a NaN, an infinity or −0 at every place.
    #[test]
    fn the_lane_passes_give_the_single_passes() {
        let single_max = |x: &[f64]| {
            let mut max = 0.0;
            for s in x {
                if s.abs() > max {
                    max = s.abs();
                }
            }
            max
        };
        for len in 0..=30 {
            let base: Vec<f64> = (0..len).map(|k| ((k * 7) % 11) as f64 - 5.3).collect();
            assert_eq!(max_abs(&base), single_max(&base), "len = {len}");
            assert!(all_finite(&base), "len = {len}");
            for place in 0..len {
                for odd in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -0.0, -1e300] {
                    let mut x = base.clone();
                    x[place] = odd;
                    assert_eq!(max_abs(&x), single_max(&x), "len = {len}, {odd} at {place}");
                    let finite = x.iter().all(|s| s.is_finite());
                    assert_eq!(all_finite(&x), finite, "len = {len}, {odd} at {place}");
                }
            }
        }
    }

    /// The clamp scales S as `s *= limit / max` does, bit for bit, and leaves an S within the
    /// limit as it is.
    #[test]
    fn the_clamp_scales_as_the_matrix_product() {
        let mut integrator = SensitivityIntegrator::new(3, 2);
        integrator.s = matrix(8, 3, 4, 0.7);
        let max = integrator.max_abs();
        let limit = 0.3;
        let expected = &integrator.s * (limit / max);
        assert!(integrator.clamp(limit));
        assert_eq!(integrator.s, expected);
        let before = integrator.s.clone();
        assert!(!integrator.clamp(1.0));
        assert_eq!(integrator.s, before);
    }

    /// A singular step matrix is refused by both sizes, and S is left as it was.
    #[test]
    fn a_singular_step_leaves_s_unchanged() {
        let (n, m) = (3, 2);
        let mut lin = linearization(n, m, 1);
        // I − h/2 A_qv − h²/4 A_qq + h³/8 A_qi J = 0 with A_qv = 2/h I and A_qq = A_qi = 0.
        lin.dqdd_dq.fill(0.0);
        lin.dqdd_dqi.fill(0.0);
        lin.dqdd_dv = DMatrix::identity(n, n) * (2.0 / 0.002);
        let rate_v = matrix(n, n, 2, 5.0);
        let mut integrator = SensitivityIntegrator::new(n, m);
        integrator.s = matrix(2 * n + m, n, 5, 0.02);
        let before = integrator.s.clone();
        let result = integrator.step_implicit_explicit(&(&lin).into(), &rate_v, 0.002);
        assert_eq!(result, Err(0));
        assert_eq!(integrator.s, before);
        let result = integrator.step_implicit_explicit_general(&(&lin).into(), &rate_v, 0.002);
        assert_eq!(result, Err(0));
        assert_eq!(integrator.s, before);
    }
}
