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

use super::closed_loop::Linearization;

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

    /// Largest |S| entry.
    pub fn max_abs(&self) -> f64 {
        self.s.amax()
    }

    /// Advances S by one implicit-trapezoid step of `h` seconds with A and B from `lin`. Fails
    /// if the step matrix is singular (S is then left unchanged).
    pub fn step_trapezoid(&mut self, lin: &Linearization, h: f64) -> Result<(), usize> {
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
        self.solve(lin.into(), h)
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
        self.solve(*stiff, h)
    }

    /// Solves (I − h/2 A) S⁺ = R for A with the blocks of `lin`, `self.r_v` holding R_v on
    /// entry; R_q = S_q + h/2 S_v and R_I = S_I − h/2 J S_q are formed here.
    fn solve(&mut self, lin: StiffPart, h: f64) -> Result<(), usize> {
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
            self.s *= limit / max;
            true
        } else {
            false
        }
    }
}
