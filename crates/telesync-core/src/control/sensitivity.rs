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
//!
//! The step is one body generic over n and m ([`crate::size`]), dispatched on once per step:
//! for sizes known at compile time its blocks live on the stack, for sizes read at run time in
//! the integrator's preallocated buffers. Every product is formed, none skipped.

use nalgebra::DMatrix;

use super::control_law::Linearization;
use super::linalg::{gemm_acc, solve_slices};
use crate::lanes::F64x2;
use crate::size::{self, with_sizes, Dim, Size};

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

/// S = ∂ξ/∂τ_O ((2n + m) × n) and the scratch its step needs.
#[derive(Debug, Clone)]
pub struct SensitivityIntegrator {
    /// The sensitivities: rows 0..n ∂q/∂τ_O, n..2n ∂q̇/∂τ_O, 2n.. ∂q_I/∂τ_O.
    pub s: DMatrix<f64>,
    n: usize,
    m: usize,
    /// R_v of the implicit-trapezoid step (n × n), from [`Self::trapezoid_rhs`].
    rhs: DMatrix<f64>,
    /// The step's blocks for sizes read at run time.
    heap: Heap,
}

/// Column-major storage of the step's blocks for sizes read at run time: S_q, S_v, R_q, R_v and
/// the step matrix (n × n each), S_I, R_I and a temporary (m × n each).
#[derive(Debug, Clone)]
struct Heap {
    square: [Vec<f64>; 5],
    wide: [Vec<f64>; 3],
}

impl SensitivityIntegrator {
    /// S(0) = 0 for n joints and m task axes.
    pub fn new(n: usize, m: usize) -> Self {
        Self {
            s: DMatrix::zeros(2 * n + m, n),
            n,
            m,
            rhs: DMatrix::zeros(n, n),
            heap: Heap {
                square: std::array::from_fn(|_| vec![0.0; n * n]),
                wide: std::array::from_fn(|_| vec![0.0; m * n]),
            },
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
        self.step(&lin.into(), None, h)
    }

    /// R_v of the implicit-trapezoid step into `self.rhs`.
    fn trapezoid_rhs(&mut self, lin: &Linearization, h: f64) {
        let (n, m) = (self.n, self.m);
        let half = 0.5 * h;
        let s_q = self.s.rows(0, n);
        let s_v = self.s.rows(n, n);
        let s_i = self.s.rows(2 * n, m);
        // R_v = S_v + h/2 (A_qq S_q + A_qv S_v + A_qi S_I) + h M⁻¹
        self.rhs.copy_from(&s_v);
        gemm_acc(
            self.rhs.as_view_mut(),
            half,
            lin.dqdd_dq.as_view(),
            s_q.as_view(),
        );
        gemm_acc(
            self.rhs.as_view_mut(),
            half,
            lin.dqdd_dv.as_view(),
            s_v.as_view(),
        );
        gemm_acc(
            self.rhs.as_view_mut(),
            half,
            lin.dqdd_dqi.as_view(),
            s_i.as_view(),
        );
        self.rhs.zip_apply(&lin.dqdd_dtau, |r, w| *r += h * w);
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
        self.step(stiff, Some(rate_v), h)
    }

    /// One step with the blocks of `lin`: implicit–explicit with the explicit rate `rate_v`,
    /// or the trapezoid with R_v in `self.rhs` for `None`.
    fn step(
        &mut self,
        lin: &StiffPart,
        rate_v: Option<&DMatrix<f64>>,
        h: f64,
    ) -> Result<(), usize> {
        with_sizes!(self.n, self.m, |n, m| self.step_sized(n, m, lin, rate_v, h))
    }

    /// [`Self::step`] for n joints and m task axes: S's blocks copied out, R_v formed (or
    /// copied from `self.rhs`), the step solved, S written on success.
    #[inline(always)]
    fn step_sized<N: Size, M: Size>(
        &mut self,
        n: N,
        m: M,
        lin: &StiffPart,
        rate_v: Option<&DMatrix<f64>>,
        h: f64,
    ) -> Result<(), usize> {
        let (nn, mn) = (n.value() * n.value(), m.value() * n.value());
        let mut square = [(); 5].map(|_| size::block::<N, N>());
        let mut wide = [(); 3].map(|_| size::block::<M, N>());
        let [sq, sv, rq, rv, lhs] = &mut square;
        let [si, ri, tmp] = &mut wide;
        let [hq, hv, hrq, hrv, hlhs] = &mut self.heap.square;
        let [hi, hri, htmp] = &mut self.heap.wide;
        let mut work = Work {
            s_q: size::storage::<N, N>(sq, hq, nn),
            s_v: size::storage::<N, N>(sv, hv, nn),
            s_i: size::storage::<M, N>(si, hi, mn),
            r_q: size::storage::<N, N>(rq, hrq, nn),
            r_v: size::storage::<N, N>(rv, hrv, nn),
            r_i: size::storage::<M, N>(ri, hri, mn),
            lhs: size::storage::<N, N>(lhs, hlhs, nn),
            tmp: size::storage::<M, N>(tmp, htmp, mn),
        };
        let (rows, tasks) = (n.value(), m.value());
        let ld = 2 * rows + tasks;
        let s = self.s.as_mut_slice();
        load(rows, rows, work.s_q, s, ld, 0);
        load(rows, rows, work.s_v, s, ld, rows);
        load(tasks, rows, work.s_i, s, ld, 2 * rows);
        match rate_v {
            Some(rate_v) => work.explicit_rhs(n, m, lin, rate_v.as_slice(), h),
            None => work.r_v.copy_from_slice(&self.rhs.as_slice()[..nn]),
        }
        work.solve(n, m, lin, h)?;
        store(rows, rows, work.r_q, s, ld, 0);
        store(rows, rows, work.r_v, s, ld, rows);
        store(tasks, rows, work.r_i, s, ld, 2 * rows);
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

/// The blocks of one step, each column-major with its rows as leading dimension: S_q, S_v,
/// R_q, R_v and the step matrix n × n; S_I, R_I and a temporary m × n.
struct Work<'a> {
    s_q: &'a mut [f64],
    s_v: &'a mut [f64],
    s_i: &'a mut [f64],
    r_q: &'a mut [f64],
    r_v: &'a mut [f64],
    r_i: &'a mut [f64],
    lhs: &'a mut [f64],
    tmp: &'a mut [f64],
}

impl Work<'_> {
    /// R_v = S_v + h Ṡ_v − h/2 (L_qq S_q + L_qv S_v + L_qi S_I), `rate_v` Ṡ_v (n × n).
    #[inline(always)]
    fn explicit_rhs<N: Dim, M: Dim>(
        &mut self,
        n: N,
        m: M,
        lin: &StiffPart,
        rate_v: &[f64],
        h: f64,
    ) {
        let (n, m) = (n.value(), m.value());
        let half = 0.5 * h;
        self.r_v.copy_from_slice(self.s_v);
        axpy(self.r_v, h, rate_v, F64x2::add);
        gemm(n, n, n, self.r_v, -half, lin.dqdd_dq.as_slice(), self.s_q);
        gemm(n, n, n, self.r_v, -half, lin.dqdd_dv.as_slice(), self.s_v);
        gemm(n, m, n, self.r_v, -half, lin.dqdd_dqi.as_slice(), self.s_i);
    }

    /// (I − h/2 A) S⁺ = R from R_v in `r_v`, A with the blocks of `lin`: S_q⁺ into `r_q`, S_v⁺
    /// into `r_v`, S_I⁺ into `r_i`.
    #[inline(always)]
    fn solve<N: Dim, M: Dim>(&mut self, n: N, m: M, lin: &StiffPart, h: f64) -> Result<(), usize> {
        let (rows, m) = (n.value(), m.value());
        let half = 0.5 * h;
        let (a_qq, a_qv) = (lin.dqdd_dq.as_slice(), lin.dqdd_dv.as_slice());
        let (a_qi, jac) = (lin.dqdd_dqi.as_slice(), lin.task_jacobian.as_slice());
        // R_q = S_q + h/2 S_v, R_I = S_I − h/2 J S_q
        self.r_q.copy_from_slice(self.s_q);
        axpy(self.r_q, half, self.s_v, F64x2::add);
        self.r_i.copy_from_slice(self.s_i);
        gemm(m, rows, rows, self.r_i, -half, jac, self.s_q);
        // Left side: I − h/2 A_qv − h²/4 A_qq + h³/8 A_qi J.
        self.lhs.fill(0.0);
        for j in 0..rows {
            self.lhs[j + j * rows] = 1.0;
        }
        axpy(self.lhs, half, a_qv, F64x2::sub);
        axpy(self.lhs, half * half, a_qq, F64x2::sub);
        gemm(rows, m, rows, self.lhs, half * half * half, a_qi, jac);
        // Right side: + h/2 A_qq R_q + h/2 A_qi (R_I − h/2 J R_q).
        gemm(rows, rows, rows, self.r_v, half, a_qq, self.r_q);
        self.tmp.copy_from_slice(self.r_i);
        gemm(m, rows, rows, self.tmp, -half, jac, self.r_q);
        gemm(rows, m, rows, self.r_v, half, a_qi, self.tmp);
        solve_slices(n, self.lhs, self.r_v, rows)?;
        // Back-substitution: S_q⁺ = R_q + h/2 S_v⁺, S_I⁺ = R_I − h/2 J S_q⁺.
        axpy(self.r_q, half, self.r_v, F64x2::add);
        gemm(m, rows, rows, self.r_i, -half, jac, self.r_q);
        Ok(())
    }
}

/// Rows `row0..row0 + rows`, columns `0..cols` of the column-major `src` (leading dimension
/// `ld`) into `dst` (rows × cols).
#[inline(always)]
fn load(rows: usize, cols: usize, dst: &mut [f64], src: &[f64], ld: usize, row0: usize) {
    let (dst, src) = (&mut dst[..rows * cols], &src[..cols * ld]);
    for j in 0..cols {
        dst[j * rows..(j + 1) * rows].copy_from_slice(&src[row0 + j * ld..row0 + j * ld + rows]);
    }
}

/// The inverse of [`load`].
#[inline(always)]
fn store(rows: usize, cols: usize, src: &[f64], dst: &mut [f64], ld: usize, row0: usize) {
    let (src, dst) = (&src[..rows * cols], &mut dst[..cols * ld]);
    for j in 0..cols {
        dst[row0 + j * ld..row0 + j * ld + rows].copy_from_slice(&src[j * rows..(j + 1) * rows]);
    }
}

/// C ← C + α A B (C rows × cols, A rows × inner, B inner × cols, column-major), by column of
/// C, then by k, every term added; the rows two at a time in the lanes of one instruction, the
/// last of an odd number alone.
#[inline(always)]
fn gemm(rows: usize, inner: usize, cols: usize, c: &mut [f64], alpha: f64, a: &[f64], b: &[f64]) {
    let (c, a, b) = (
        &mut c[..rows * cols],
        &a[..rows * inner],
        &b[..inner * cols],
    );
    for j in 0..cols {
        let cj = &mut c[j * rows..(j + 1) * rows];
        for k in 0..inner {
            let bkj = alpha * b[k + j * inner];
            let (ak, pair) = (&a[k * rows..(k + 1) * rows], F64x2::splat(bkj));
            for i in (0..rows / 2).map(|p| 2 * p) {
                let (ci, ai) = (F64x2::new(cj[i], cj[i + 1]), F64x2::new(ak[i], ak[i + 1]));
                [cj[i], cj[i + 1]] = ci.add(ai.mul(pair)).lanes();
            }
            if rows % 2 == 1 {
                cj[rows - 1] += ak[rows - 1] * bkj;
            }
        }
    }
}

/// y ← op(y, α x) entry by entry (`op` adds or subtracts), x and y of one length, two entries
/// at a time in the lanes of one instruction, the last of an odd count alone.
#[inline(always)]
fn axpy(y: &mut [f64], alpha: f64, x: &[f64], op: impl Fn(F64x2, F64x2) -> F64x2) {
    let len = y.len();
    let x = &x[..len];
    let a = F64x2::splat(alpha);
    for e in (0..len / 2).map(|p| 2 * p) {
        let (ye, xe) = (F64x2::new(y[e], y[e + 1]), F64x2::new(x[e], x[e + 1]));
        [y[e], y[e + 1]] = op(ye, a.mul(xe)).lanes();
    }
    if len % 2 == 1 {
        let last = len - 1;
        [y[last], _] = op(F64x2::splat(y[last]), F64x2::splat(alpha * x[last])).lanes();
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

    /// A = [[0, I, 0], [A_qq, A_qv, A_qi], [−J, 0, 0]] ((2n + m) square) from `lin`'s blocks.
    fn full_a(lin: &Linearization, n: usize, m: usize) -> DMatrix<f64> {
        let mut a = DMatrix::zeros(2 * n + m, 2 * n + m);
        a.view_mut((0, n), (n, n)).fill_with_identity();
        a.view_mut((n, 0), (n, n)).copy_from(&lin.dqdd_dq);
        a.view_mut((n, n), (n, n)).copy_from(&lin.dqdd_dv);
        a.view_mut((n, 2 * n), (n, m)).copy_from(&lin.dqdd_dqi);
        a.view_mut((2 * n, 0), (m, n))
            .copy_from(&(-&lin.task_jacobian));
        a
    }

    /// Both steps solve their (2n + m)-square systems, as nalgebra's LU solves them to
    /// rounding, for every n (known at compile time or not) and number of task axes: the
    /// implicit–explicit (I − h/2 L) S⁺ = S + h Ṡ − h/2 L S and the trapezoid
    /// (I − h/2 A) S⁺ = (I + h/2 A) S + h B. The sizes known at compile time give the numbers
    /// of the same body at the sizes read at run time, bit for bit.
    #[test]
    fn both_steps_solve_their_systems_at_every_size() {
        let h = 0.002;
        for n in 1..=crate::cholesky::FIXED_MAX + 2 {
            for m in 1..=3 {
                let lin = linearization(n, m, n + m);
                let rate_v = matrix(n, n, n * m, 5.0);
                let mut start = SensitivityIntegrator::new(n, m);
                start.s = matrix(2 * n + m, n, 3 * n + m, 0.02);
                // A zero entry, as S = 0 has at the start.
                start.s[(0, 0)] = 0.0;
                let a = full_a(&lin, n, m);
                let implicit = DMatrix::identity(2 * n + m, 2 * n + m) - &a * (0.5 * h);
                let lu = implicit.clone().lu();
                let close = |x: &DMatrix<f64>, y: &DMatrix<f64>| (x - y).amax() <= 1e-11 * y.amax();
                // Implicit–explicit: Ṡ's velocity rows are rate_v, the others A's.
                let mut rate = &a * &start.s;
                rate.rows_mut(n, n).copy_from(&rate_v);
                let expected = lu
                    .solve(&(&start.s + &rate * h - &a * &start.s * (0.5 * h)))
                    .unwrap();
                let (mut sized, mut run_time) = (start.clone(), start.clone());
                sized
                    .step_implicit_explicit(&(&lin).into(), &rate_v, h)
                    .unwrap();
                let (dn, dm) = (size::Dyn(n), size::Dyn(m));
                run_time
                    .step_sized(dn, dm, &(&lin).into(), Some(&rate_v), h)
                    .unwrap();
                assert_ne!(sized.s, start.s, "n = {n}, m = {m}: the step moved S");
                assert!(
                    close(&sized.s, &expected),
                    "implicit–explicit, n = {n}, m = {m}"
                );
                assert_eq!(sized.s, run_time.s, "implicit–explicit, n = {n}, m = {m}");
                // Trapezoid: B = [0; ∂q̈/∂τ_O; 0].
                let mut b = DMatrix::zeros(2 * n + m, n);
                b.rows_mut(n, n).copy_from(&lin.dqdd_dtau);
                let explicit = DMatrix::identity(2 * n + m, 2 * n + m) + &a * (0.5 * h);
                let expected = lu.solve(&(explicit * &start.s + b * h)).unwrap();
                let (mut sized, mut run_time) = (start.clone(), start.clone());
                sized.step_trapezoid(&lin, h).unwrap();
                run_time.trapezoid_rhs(&lin, h);
                run_time
                    .step_sized(dn, dm, &(&lin).into(), None, h)
                    .unwrap();
                assert!(close(&sized.s, &expected), "trapezoid, n = {n}, m = {m}");
                assert_eq!(sized.s, run_time.s, "trapezoid, n = {n}, m = {m}");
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
        let lin = (&lin).into();
        let result = integrator.step_sized(size::Dyn(n), size::Dyn(m), &lin, Some(&rate_v), 0.002);
        assert_eq!(result, Err(0));
        assert_eq!(integrator.s, before);
    }
}
