//! The envelope, the shares and the brakes (`docs/guard.md`): each joint's σ_i, b_i and trial
//! acceleration, the bound that proves every σ_i zero, and the arm's [`Shares`] with the trial
//! τ = M q̈ + N, written once for every size D (`Const<N>` on the stack, `Dyn` in the guard's
//! workspace).

use nalgebra::allocator::Allocator;
use nalgebra::{DMatrix, DVector, DefaultAllocator, Dim, OVector, U1};

use super::LimitGuardParams;
use crate::control::ControllerParams;
use crate::RobotModel;

/// Time constant, in blending bands T_w, of the velocity decay that replaces the scaled-back
/// part of the command: joints the guard slows down come to rest instead of coasting, so that
/// their velocity terms do not load the braking joint.
pub const SETTLE_BANDS: f64 = 10.0;

/// Most the guard asks of a joint's brake, in multiples of its a_i: twice what the default a_i
/// keeps in reserve.
pub const MAX_BRAKE_FACTOR: f64 = 2.0;

/// Relative slack of [`LimitGuardParams::clear_of_envelope`]'s comparisons: far more than the
/// rounding of their own operations (2⁻⁵³ each).
const CLEAR_SLACK: f64 = 1e-12;

impl LimitGuardParams {
    /// Whether no joint can reach its braking band, position or speed, this period: a
    /// sufficient condition for the guard to be silent (every σ_i = 0, so τ = τ_c), without
    /// its shares' divisions, clamps and brakes, for the commanded accelerations `qdd` (n) at the
    /// measured (q, q̇) (n each). `false` says only that it does not hold; the guard's full
    /// computation then decides.
    ///
    /// With the shares' own speeds u⁺ (towards each line, and |q̇_i|⁺ for the speed limit) and
    /// distances d, formed by the same floating-point operations: u⁺ + w ≤ √(2 a_i d) gives
    /// u⁺ − ū(d) ≤ −w, so σ = 1 + (u⁺ − ū) / w ≤ 0 after rounding (rounding is monotone, and −w
    /// and −1 are exact); |q̇_i|⁺ + min(w, v̄_i / 2) ≤ v̄_i gives σ_v ≤ 0 likewise. The
    /// comparisons are made with the relative slack [`CLEAR_SLACK`] for their own rounding; a
    /// joint beyond its inner line (a square root of a negative) and NaN anywhere fail them.
    #[inline(always)]
    pub(crate) fn clear_of_envelope(
        &self,
        params: &ControllerParams,
        q: &[f64],
        v: &[f64],
        qdd: &[f64],
    ) -> bool {
        let n = qdd.len();
        let period = params.period;
        let ahead = |speed: f64, accel: f64| speed + period * accel.max(0.0);
        let joints = q[..n]
            .iter()
            .zip(&v[..n])
            .zip(qdd)
            .zip(&params.joint_center[..n])
            .zip(&params.joint_limit[..n])
            .zip(&self.deceleration[..n])
            .zip(&self.speed_limit[..n]);
        let within = |speed: f64, room: f64| speed <= room * (1.0 - CLEAR_SLACK);
        let mut clear = true;
        for ((((((&q, &v), &qdd), &center), &limit), &a), &speed) in joints {
            let x = q - center;
            let reach = limit - self.margin;
            let width = a * self.band;
            let upper = ahead(v, qdd) + width;
            let lower = ahead(-v, -qdd) + width;
            // signum(q̇) q̈_c, as in the shares (a NaN q̇ fails `upper` already).
            let towards_qdd = if v.is_sign_negative() { -qdd } else { qdd };
            let moving = ahead(v.abs(), towards_qdd) + speed_band(width, speed);
            // `&` rather than `&&`: no branch per joint.
            clear &= within(upper, (2.0 * a * (reach - x)).sqrt())
                & within(lower, (2.0 * a * (reach + x)).sqrt())
                & within(moving, speed);
        }
        clear
    }
}

/// Joint i's share σ_i (signed: −σ b towards the upper line, +σ b the lower), its brake b_i and
/// whether σ_i is its speed share σ_v,i, at x = q_i − c_i, the range q*_i (`limit`), a_i, q̇_i,
/// q̈_c,i and v̄_i.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn joint_share(
    g: &LimitGuardParams,
    period: f64,
    x: f64,
    limit: f64,
    a: f64,
    v: f64,
    qdd: f64,
    speed_limit: f64,
) -> (f64, f64, bool) {
    let ahead = |speed: f64, accel: f64| speed + period * accel.max(0.0);
    let reach = limit - g.margin;
    let width = a * g.band;
    let upper = brake_fraction(reach - x, ahead(v, qdd), a, width);
    let lower = brake_fraction(reach + x, ahead(-v, -qdd), a, width);
    let (sigma, brake) = if upper >= lower {
        (-upper, braking_deceleration(reach - x, v, a))
    } else {
        (lower, braking_deceleration(reach + x, -v, a))
    };
    // signum(q̇) q̈_c and −signum(q̇) σ_v, the products by ±1 as the sign flips they are (for
    // a NaN q̇, signum's NaN reaches neither: u⁺ is NaN through |q̇| and σ_v = 1 = |σ|).
    let backwards = v.is_sign_negative();
    let towards_qdd = if backwards { -qdd } else { qdd };
    let fast = speed_fraction(ahead(v.abs(), towards_qdd), speed_limit, width);
    if fast > sigma.abs() {
        (if backwards { fast } else { -fast }, a, true)
    } else {
        (sigma, brake, false)
    }
}

/// The deceleration b the brake asks for at a distance `d` from the inner line and a speed `u`
/// towards it: a on or below the parabola, u² / (2d) above it (what stops the joint in d), at
/// most [`MAX_BRAKE_FACTOR`] a; continuous in (d, u).
fn braking_deceleration(d: f64, u: f64, a: f64) -> f64 {
    let most = MAX_BRAKE_FACTOR * a;
    if u <= 0.0 {
        a
    } else if d <= 0.0 {
        most
    } else {
        // `clamp(a, most)` without its check of a ≤ most (a > 0: validated).
        let stop = u * u / (2.0 * d);
        if stop < a {
            a
        } else if stop > most {
            most
        } else {
            stop
        }
    }
}

/// σ_v for a speed `u` (its size) against the speed limit `limit`: the band is a_i T_w wide, at
/// most half the limit (so that a joint at rest is never braked).
fn speed_fraction(u: f64, limit: f64, width: f64) -> f64 {
    unit_share(1.0 + (u - limit) / speed_band(width, limit))
}

/// The speed share's band, `width.min(0.5 * limit)` by one comparison: `f64::min`'s value where
/// the two differ, also where one is NaN (for a NaN `width`, `half`; for a NaN `half` the share is
/// NaN, so 1, either way).
#[inline(always)]
fn speed_band(width: f64, limit: f64) -> f64 {
    let half = 0.5 * limit;
    if width < half {
        width
    } else {
        half
    }
}

/// σ for a distance `d` to the inner line and a speed `u` towards it.
fn brake_fraction(d: f64, u: f64, a: f64, width: f64) -> f64 {
    let allowed = (2.0 * a * d.max(0.0)).sqrt();
    unit_share(1.0 + (u - allowed) / width)
}

/// A share σ = 1 + y clamped to [0, 1], NaN (from inputs the step has already refused, which would
/// pass `clamp`) taken as 1: braking. Two comparisons, `if σ < 1 { σ } else { 1 }` (1 for NaN),
/// then `if σ > 0 { σ } else { 0 }`: `clamp`'s values, since 1 + y is never −0.
#[inline(always)]
fn unit_share(sigma: f64) -> f64 {
    let below_one = if sigma < 1.0 { sigma } else { 1.0 };
    if below_one > 0.0 {
        below_one
    } else {
        0.0
    }
}

/// −q̇_i / T_s, the velocity decay's acceleration for the joint speed `v`.
#[inline(always)]
fn settle_acceleration(v: f64, g: &LimitGuardParams) -> f64 {
    -v / (SETTLE_BANDS * g.band)
}

/// q̈_i of the trial (λ, κ) = (`scale`, `decay`) for joint i's share σ_i (`sigma`), brake b_i,
/// q̈_c,i (`command`) and decay −q̇_i / T_s (`settle`): (1 − |σ_i|) (λ q̈_c,i + (1 − λ) κ (−q̇_i / T_s))
/// − σ_i b_i, the speed brakes yielding with κ.
#[inline(always)]
fn joint_acceleration(
    sigma: f64,
    speeding: bool,
    brake: f64,
    command: f64,
    settle: f64,
    scale: f64,
    decay: f64,
) -> f64 {
    // The speed brakes yield with the decay: the position brakes come first.
    let held = if speeding { decay } else { 1.0 };
    (1.0 - sigma.abs()) * (scale * command + (1.0 - scale) * decay * settle) + held * sigma * brake
}

/// (λ, κ) for the share x solved for: (x, 1) where λ is (the command scaled back beside the full
/// decay), (0, x) where κ is (the decay scaled back at λ = 0).
#[inline(always)]
pub(super) fn shares_of(lambda_fits: bool, share: f64) -> (f64, f64) {
    if lambda_fits {
        (share, 1.0)
    } else {
        (0.0, share)
    }
}

/// The largest x ∈ [0, 1] for which τ₀ + x (τ₁ − τ₀) is within every joint's effort limit
/// (`effort`), given that τ₀ (`start`, n) is; τ₁ is `end` (n). Exact, where a bisection would
/// stop short of it.
#[inline(always)]
pub(super) fn largest_fitting_share(
    start: &[f64],
    end: &[f64],
    effort: impl Iterator<Item = f64>,
) -> f64 {
    // `share.min(ratio)` by one comparison: share is never NaN, so this is f64::min's value (a
    // NaN ratio leaves share as it is).
    let smaller = |share: f64, ratio: f64| if ratio < share { ratio } else { share };
    let mut share = 1.0_f64;
    for ((&t0, &t1), effort) in start.iter().zip(end.iter()).zip(effort) {
        let slope = t1 - t0;
        if slope > 0.0 {
            share = smaller(share, (effort - t0) / slope);
        } else if slope < 0.0 {
            share = smaller(share, (-effort - t0) / slope);
        }
    }
    share.clamp(0.0, 1.0)
}

/// The measured (q, q̇) (n each) with M (n × n) and N = C q̇ + B q̇ + G (n) there: what the
/// guard reads of the state and the model.
pub(super) struct AtState<'a> {
    pub q: &'a [f64],
    pub v: &'a [f64],
    pub mass_matrix: &'a DMatrix<f64>,
    pub bias: &'a DVector<f64>,
}

/// The arm's shares and what its trials read and write, n = D joints each: `Const<N>` on the
/// stack for chains of a size known when compiled, `Dyn` in the guard's workspace otherwise.
#[derive(Debug, Clone)]
pub(super) struct Shares<D: Dim>
where
    DefaultAllocator: Allocator<D>,
{
    /// σ_i, signed as [`joint_share`] gives it.
    pub sigma: OVector<f64, D>,
    /// Whether joint i's σ is its speed share σ_v (yields to the position brakes).
    pub speeding: OVector<bool, D>,
    /// b_i.
    pub brake: OVector<f64, D>,
    /// q̈_c = M⁻¹ (τ_c − N), the commanded acceleration.
    pub command: OVector<f64, D>,
    /// −q̇_i / T_s, the velocity decay's acceleration.
    pub settle: OVector<f64, D>,
    /// The effort limits τ̄_i.
    pub effort: OVector<f64, D>,
    /// q̈ of the last trial.
    pub accel: OVector<f64, D>,
    /// τ = M q̈ + N of the last trial (λ, κ), and of the trial at the end of the share solved for.
    pub trial: OVector<f64, D>,
    pub trial_end: OVector<f64, D>,
}

impl<D: Dim> Shares<D>
where
    DefaultAllocator: Allocator<D>,
{
    /// Zeros (and no speed shares) for `n` joints.
    #[inline(always)]
    pub fn zeros(n: D) -> Self {
        let zeros = || OVector::<f64, D>::zeros_generic(n, U1);
        Self {
            sigma: zeros(),
            speeding: OVector::from_element_generic(n, U1, false),
            brake: zeros(),
            command: zeros(),
            settle: zeros(),
            effort: zeros(),
            accel: zeros(),
            trial: zeros(),
            trial_end: zeros(),
        }
    }

    /// n, the number of joints.
    #[inline(always)]
    pub fn len(&self) -> usize {
        self.command.nrows()
    }

    /// Each joint's [`joint_share`] from q̈_c in `self.command` at the measured (q, q̇); returns
    /// the number of joints with σ_i ≠ 0.
    #[inline(always)]
    pub fn shares(
        &mut self,
        g: &LimitGuardParams,
        params: &ControllerParams,
        q: &[f64],
        v: &[f64],
    ) -> usize {
        let n = self.len();
        let (q, v, command) = (&q[..n], &v[..n], &self.command.as_slice()[..n]);
        let (center, limit) = (&params.joint_center[..n], &params.joint_limit[..n]);
        let (deceleration, speed_limit) = (&g.deceleration[..n], &g.speed_limit[..n]);
        let (sigma, brake) = (self.sigma.as_mut_slice(), self.brake.as_mut_slice());
        let speeding = self.speeding.as_mut_slice();
        let mut braking = 0;
        for i in 0..n {
            (sigma[i], brake[i], speeding[i]) = joint_share(
                g,
                params.period,
                q[i] - center[i],
                limit[i],
                deceleration[i],
                v[i],
                command[i],
                speed_limit[i],
            );
            braking += (sigma[i] != 0.0) as usize;
        }
        braking
    }

    /// The velocity decay −q̇_i / T_s at the measured q̇ (`v`) and the effort limits of `model`,
    /// for the trials.
    #[inline(always)]
    pub fn prepare_trials(&mut self, g: &LimitGuardParams, model: &RobotModel, v: &[f64]) {
        let n = self.len();
        let (settle, effort) = (self.settle.as_mut_slice(), self.effort.as_mut_slice());
        let (v, joints) = (&v[..n], &model.joints[..n]);
        for i in 0..n {
            settle[i] = settle_acceleration(v[i], g);
            effort[i] = joints[i].limits.effort;
        }
    }

    /// The trial τ = M q̈ + N for the shares (λ, κ) = (`scale`, `decay`) into `self.trial`;
    /// whether it is within every joint's effort limit.
    #[inline(always)]
    pub fn trial_fits(&mut self, at_state: &AtState, scale: f64, decay: f64) -> bool {
        let n = self.len();
        let (sigma, speeding) = (self.sigma.as_slice(), self.speeding.as_slice());
        let (brake, command) = (self.brake.as_slice(), self.command.as_slice());
        let (settle, accel) = (self.settle.as_slice(), self.accel.as_mut_slice());
        for i in 0..n {
            accel[i] = joint_acceleration(
                sigma[i],
                speeding[i],
                brake[i],
                command[i],
                settle[i],
                scale,
                decay,
            );
        }
        let trial = self.trial.as_mut_slice();
        mass_times_plus_bias(at_state.mass_matrix, at_state.bias, accel, trial);
        let effort = self.effort.as_slice();
        let mut within = true;
        for i in 0..n {
            within &= trial[i].abs() <= effort[i];
        }
        within
    }
}

/// τ = N + M q̈ into `out` (n) for the accelerations `accel` (n), M (n × n) and N (`bias`, n):
/// the operations of nalgebra's `gemv(1, M, q̈, 1)` on N (column by column, τ_i ← M_ij q̈_j + τ_i,
/// a sum of two, so in either order; the products by 1 exact), on the column-major storage
/// without its checks.
#[inline(always)]
pub(super) fn mass_times_plus_bias(
    mass_matrix: &DMatrix<f64>,
    bias: &DVector<f64>,
    accel: &[f64],
    out: &mut [f64],
) {
    let n = out.len();
    let (mass_matrix, accel) = (&mass_matrix.as_slice()[..n * n], &accel[..n]);
    out.copy_from_slice(&bias.as_slice()[..n]);
    for j in 0..n {
        let x = accel[j];
        for i in 0..n {
            out[i] += mass_matrix[i + j * n] * x;
        }
    }
}
