//! The joint-limit guard: a braking envelope on each joint that acts on the torque directly, so
//! that no joint reaches its limit whatever the PID and the optimal term ask.
//!
//! Why not the barrier alone: the joint-limit barrier of I_a acts through the gradient flow
//! τ̇_O = −Γ ∇I_a, whose gain (Γ = 0.1) is far too slow to hold a joint against a Cartesian PID
//! of K_P = 1000 N/m that wants the tool where the joint cannot go. The guard therefore works on
//! the torque sent, within the effort limits, and needs neither S nor τ_O.
//!
//! The envelope. Joint i has the range c_i ± q*_i; the guard stops it at the inner line
//! c_i ± (q*_i − δ), δ = [`LimitGuardParams::margin`]. Towards the upper line let
//! d = q*_i − δ − (q_i − c_i) be the distance left and u = q̇_i the speed towards it (towards the
//! lower line d = q*_i − δ + (q_i − c_i), u = −q̇_i). A joint that brakes with a deceleration a_i
//! ([`LimitGuardParams::deceleration`]) stops within d exactly when
//!
//!   u ≤ ū(d) = √(2 a_i max(d, 0)),
//!
//! the braking parabola u² = 2 a d (a control-barrier function h = d − u²/(2a) ≥ 0 on the
//! position-velocity plane). Each joint gets a braking share over a band of speed w = a_i T_w
//! below the parabola (T_w = [`LimitGuardParams::band`]):
//!
//!   σ_i = clamp(1 + (u⁺ − ū(d)) / w, 0, 1),   u⁺ = u + T max(±q̈_c,i, 0),
//!
//! zero wherever the joint can still stop with speed to spare, one on the parabola and beyond it
//! (at rest on the inner line, d = 0, u = 0, too: the joint is pushed back inside).
//!
//! One period ahead. The torque is held for a control period T, so σ is taken at u⁺, the speed
//! towards the line the commanded acceleration q̈_c (below) gives at the end of the period, not
//! at u. On a light joint the command can add more than the band w in one period (a Panda
//! wrist: |q̈_c| of thousands of rad/s², w = a T_w of a few tenths of a rad/s), and a joint
//! carried from below the band to above the parabola in one tick cannot be brought back
//! within d by b ≤ 2a (u > √2 ū(d)). With u⁺: if u⁺ ≥ ū the joint is braked at b ≥ a for the
//! whole period, u decreases and stays on or below the parabola (up to O(T²), which δ covers);
//! if u⁺ < ū − w, the command is kept and the next tick's u = u⁺ < ū(d) − w ≤ ū(d − uT) on the
//! parabola's slope (dū/dd · uT = a T u/ū ≤ a T ≤ w), so it is still below the parabola; in
//! between, the brake only lowers u⁺.
//!
//! Speed limits. The brake must fit the effort limits, and the velocity-product terms of
//! N = C(q, q̇) q̇ + … grow as |q̇|²: a Panda driven by a saturated Cartesian PID towards targets
//! beyond reach swings its forearm to 13 rad/s, where N on the shoulder alone is 117 N·m
//! against an effort of 87 N·m, and no torque brakes it. The guard therefore also holds each
//! joint's speed below v̄_i ([`LimitGuardParams::speed_limit`], the model's velocity limit; the
//! Panda's 2.175 and 2.61 rad/s): a second share
//!
//!   σ_v,i = clamp(1 + (|q̇_i|⁺ − v̄_i) / min(w, v̄_i / 2), 0, 1)
//!
//! with the brake a_i against the velocity, the larger of σ_i and σ_v,i acting. Within the
//! speed limits the velocity terms are a small part of the effort and the brake fits. (The
//! alternative of giving the braking joints their accelerations with every other torque free,
//! a least-change torque with the brakes as equality constraints, was tried and is worse: the
//! free joints get accelerations of hundreds of rad/s² in one period and outrun their own
//! bands; the failure is in the state the arm reaches, not in how one tick's torque is shared.)
//!
//! Acting on accelerations. Braking one joint by its own torque is not enough on a coupled arm:
//! the other joints' torques reach it through M⁻¹ (a Panda's shoulder at full effort drives its
//! wrist past any brake the wrist has). So the guard works with the model: q̈_c = M⁻¹(τ_c − N)
//! is the acceleration the commanded torque τ_c gives (N = C q̇ + B q̇ + G; M, its Cholesky
//! factor and N are those the paper's controller has just computed at the measured state for
//! its own closed loop, [`LimitGuard::apply_at_dynamics`], or the guard's own forward dynamics,
//! [`LimitGuard::apply`]), and where some σ_i > 0 the guard asks for
//!
//!   q̈_i = (1 − σ_i) (λ q̈_c,i − (1 − λ) q̇_i / T_s) ∓ σ_i b_i   (∓: towards the inside),
//!   τ = M q̈ + N,
//!
//! b_i = clamp(u² / (2d), a_i, 2 a_i): a_i on the parabola, more above it (a joint that one
//! control period of commanded acceleration carried past the band is brought back to the
//! parabola instead of sliding along a higher one),
//!
//! with λ ∈ [0, 1] the largest value for which τ is within the effort limits (τ is affine in λ,
//! so this λ is where the first joint's torque meets its limit, found exactly): the braking
//! joints get their deceleration whatever the others do, and the rest of the command is scaled
//! back until the brake fits, the part taken away replaced by a decay of each joint's
//! velocity with the time constant T_s = [`SETTLE_BANDS`] T_w (a joint left coasting at speed
//! would load the braking one through its velocity terms); where even λ = 0 does not fit, the
//! decay is scaled back the same way, and only a brake that does not fit with neither is
//! reported as saturated. Where the guard is silent τ = τ_c, untouched; σ and λ vary
//! continuously, so does τ.
//!
//! The deceleration a_i. The default ([`LimitGuardParams::for_model`]) sizes it from the model:
//!
//!   a_i = ½ (τ_b,i − Ḡ_i) / M̄_ii,
//!
//! with τ_b,i the effort limit, M̄_ii ≥ M_ii(q) and Ḡ_i ≥ |G_i(q)| for every q (see
//! [`diagonal_inertia_bound`]): half of what the joint's own effort gives against the worst
//! gravity, the other half left for the coupling and velocity terms of M q̈ + N. Domain: the
//! guarantee holds for states inside the envelope (h ≥ 0; a start at rest strictly inside the
//! inner line is) as long as the brake fits the effort at λ = 0; where it does not (a fast arm
//! whose velocity terms exceed the effort, or τ_b,i ≤ Ḡ_i, where a_i falls back to 5 % of
//! τ_b,i / M̄_ii) the torque is cut to the effort limits and the step reports the guard as
//! saturated. A joint started faster than its parabola allows is braked at once, but may pass
//! the inner line by u² / (2a) − d. The closed-loop tests check the shipped robots from starts
//! across their ranges, moving, with targets beyond the limits.
//!
//! Anti-windup. While some σ_i > 0 the controller keeps the PID's integral q_I at its value
//! from before the tick (see [`super::Controller::step`]): the error the guard causes by holding
//! the arm back is not integrated, so that the tool does not overshoot once it lets go.
//!
//! The sensitivities. The closed-loop model f(ξ, τ_O) behind S = ∂ξ/∂τ_O leaves the guard out,
//! on purpose. Where the guard is silent (all but 194 of the 30 000 ticks of the paper's
//! experiment) its torque is τ_c itself and f is exact. Where it acts, the map τ_c ↦ τ is piecewise:
//! the braking joints' accelerations are fixed by the brake, so ∂q̈_i/∂τ_O = 0 there, the rest is
//! scaled by a λ that the effort limits set, and the pieces (which joints brake, whether λ < 1) switch
//! from tick to tick; its derivative exists only almost everywhere and S, the integral of
//! those derivatives along the run, would jump with every switch. Leaving it out, the gradient
//! ∇_τO I_a is that of the law the guard protects, and the gradient flow can at worst push τ_O
//! against a brake that overrides it: τ_O is then held by its box, and the divergence monitor
//! resets it if it stays at its bound. The model stays right as long as the guard stays rare: on
//! a redundant slave that takes a damped null space (`null_space.rs`): undamped, the optimal
//! term drove arm7's null space into the guard on 16 702 of 30 000 ticks of the paper's task and
//! S, integrated without the guard, ran into its limit (10 resets); damped, the guard acts on the
//! 63 ticks of the start, as with τ_O = 0.

use nalgebra::{DMatrix, DVector};

use super::ControllerParams;
use crate::dynamics::forward_dynamics;
use crate::model::JointKind;
use crate::{cholesky, ModelError, RobotData, RobotModel};

/// Settings of the joint-limit guard (n = number of joints).
#[derive(Debug, Clone, PartialEq)]
pub struct LimitGuardParams {
    /// Whether the guard acts (on by default).
    pub enabled: bool,
    /// Deceleration a_i the braking envelope assumes (n, rad/s² or m/s²).
    pub deceleration: Vec<f64>,
    /// Distance δ kept from each limit (rad or m): the envelope stops joints at c ± (q* − δ).
    pub margin: f64,
    /// Time T_w of the blending band (s): the brake ramps in over the speeds a T_w below the
    /// braking parabola.
    pub band: f64,
    /// Speed v̄_i each joint is held to (n, rad/s or m/s; infinite: none): the brake also ramps
    /// in over the speeds a_i T_w below v̄_i, against the velocity.
    pub speed_limit: Vec<f64>,
}

/// Acceleration assumed, for a joint without an effort limit, to size its brake (rad/s²).
pub const UNLIMITED_JOINT_BRAKE_ACCELERATION: f64 = 50.0;

/// The torque τ_b,i each joint can brake with (n, N·m or N): its effort limit, or, where the model
/// has none, Ḡ_i + M̄_ii · `UNLIMITED_JOINT_BRAKE_ACCELERATION` (50 rad/s²; see [`diagonal_inertia_bound`]).
pub fn brake_torques(model: &RobotModel) -> Vec<f64> {
    model
        .joints
        .iter()
        .zip(diagonal_inertia_bound(model))
        .map(|(joint, (inertia, gravity))| {
            let effort = joint.limits.effort;
            if effort.is_finite() {
                effort
            } else {
                gravity + inertia * UNLIMITED_JOINT_BRAKE_ACCELERATION
            }
        })
        .collect()
}

impl LimitGuardParams {
    /// The guard for `model` under `params`: a_i = ½ (τ_b,i − Ḡ_i) / M̄_ii from the
    /// [`brake_torques`] (see the module doc), δ = 0.05 rad (or a fifth of the smallest q*), and
    /// a band of five control periods; v̄ the model's velocity limits (infinite where it has none).
    pub fn for_model(model: &RobotModel, params: &ControllerParams) -> Self {
        let deceleration = brake_torques(model)
            .into_iter()
            .zip(diagonal_inertia_bound(model))
            .map(|(brake, (inertia, gravity))| {
                let spare = if brake > gravity {
                    0.5 * (brake - gravity)
                } else {
                    0.05 * brake
                };
                spare / inertia
            })
            .collect();
        let smallest_range = params
            .joint_limit
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        Self {
            enabled: true,
            deceleration,
            margin: 0.05_f64.min(0.2 * smallest_range),
            band: 5.0 * params.period,
            speed_limit: model.joints.iter().map(|j| j.limits.velocity).collect(),
        }
    }

    /// Checks sizes and ranges for an n-joint robot with the efforts of `model`.
    pub fn validate(&self, model: &RobotModel, params: &ControllerParams) -> Result<(), String> {
        let n = model.dof();
        if self.deceleration.len() != n {
            return Err(format!(
                "deceleration has {} entries, the robot needs {n}",
                self.deceleration.len()
            ));
        }
        for (i, &a) in self.deceleration.iter().enumerate() {
            if !(a.is_finite() && a > 0.0) {
                return Err(format!("deceleration[{i}] = {a}: expected a finite a > 0"));
            }
        }
        let within = params.joint_limit.iter().all(|&l| self.margin < l);
        if !(self.margin.is_finite() && self.margin >= 0.0 && within) {
            return Err(format!(
                "margin = {}: expected 0 ≤ δ < every q* {:?}",
                self.margin, params.joint_limit
            ));
        }
        if !(self.band.is_finite() && self.band > 0.0) {
            return Err(format!("band = {} s: expected a finite T_w > 0", self.band));
        }
        if self.speed_limit.len() != n {
            return Err(format!(
                "speed_limit has {} entries, the robot needs {n}",
                self.speed_limit.len()
            ));
        }
        for (i, &s) in self.speed_limit.iter().enumerate() {
            if !(s > 0.0) {
                return Err(format!(
                    "speed_limit[{i}] = {s}: expected v̄ > 0 (infinite: none)"
                ));
            }
        }
        Ok(())
    }
}

/// Time constant, in blending bands T_w, of the velocity decay that replaces the scaled-back
/// part of the command: joints the guard slows down come to rest instead of coasting, so that
/// their velocity terms do not load the braking joint.
pub const SETTLE_BANDS: f64 = 10.0;

/// The largest x ∈ [0, 1] for which τ₀ + x (τ₁ − τ₀) is within every joint's effort limit
/// (`effort`), given that τ₀ (`start`, n) is; τ₁ is `end` (n). Exact, where a bisection would
/// stop short of it.
#[inline(always)]
fn largest_fitting_share(start: &[f64], end: &[f64], effort: impl Iterator<Item = f64>) -> f64 {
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

/// What the guard did in one step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GuardAction {
    /// Joints with σ > 0.
    pub braking: usize,
    /// λ, the share of the command kept beside the brake (1 where the guard is silent).
    pub command_scale: f64,
    /// Whether the brake did not fit the effort limits even at λ = 0 (outside the domain).
    pub saturated: bool,
}

/// The guard with its preallocated workspace.
#[derive(Debug, Clone)]
pub struct LimitGuard {
    pub params: LimitGuardParams,
    /// The forward dynamics of [`LimitGuard::apply`] (unused by [`LimitGuard::apply_at_dynamics`]).
    data: RobotData<f64>,
    work: Workspace,
}

/// The guard's per-joint buffers (n each).
#[derive(Debug, Clone)]
struct Workspace {
    sigma: Vec<f64>,
    /// Whether joint i's σ is its speed share σ_v (yields to the position brakes).
    speeding: Vec<bool>,
    brake: Vec<f64>,
    /// q̈_c = M⁻¹ (τ_c − N), the commanded acceleration.
    command: DVector<f64>,
    /// −q̇_i / T_s, the velocity decay's acceleration.
    settle: Vec<f64>,
    accel: DVector<f64>,
    /// τ = M q̈ + N of the last trial (λ, κ), and of the trial at the end of the share solved for.
    trial: DVector<f64>,
    trial_end: DVector<f64>,
}

/// The measured (q, q̇) with M and N = C q̇ + B q̇ + G there: what the guard reads of the state
/// and the model.
struct AtState<'a> {
    q: &'a [f64],
    v: &'a [f64],
    mass_matrix: &'a DMatrix<f64>,
    bias: &'a DVector<f64>,
}

impl LimitGuard {
    pub fn new(model: &RobotModel, params: LimitGuardParams) -> Self {
        let n = model.dof();
        Self {
            params,
            data: RobotData::new(model),
            work: Workspace {
                sigma: vec![0.0; n],
                speeding: vec![false; n],
                brake: vec![0.0; n],
                command: DVector::zeros(n),
                settle: vec![0.0; n],
                accel: DVector::zeros(n),
                trial: DVector::zeros(n),
                trial_end: DVector::zeros(n),
            },
        }
    }

    /// Applies the guard to the commanded torque `tau` (n, within the effort limits) at the
    /// measured (q, q̇), in place (see the module doc), with its own forward dynamics at (q, q̇).
    pub fn apply(
        &mut self,
        model: &RobotModel,
        params: &ControllerParams,
        q: &[f64],
        v: &[f64],
        tau: &mut [f64],
    ) -> Result<GuardAction, ModelError> {
        if !self.params.enabled {
            return Ok(GuardAction::silent());
        }
        // q̈_c = M⁻¹ (τ_c − N): the speed each joint would have one control period on.
        forward_dynamics(model, &mut self.data, q, v, tau)?;
        if self
            .params
            .clear_of_envelope(params, q, v, self.data.qdd.as_slice())
        {
            return Ok(GuardAction::silent());
        }
        self.work.command.copy_from(&self.data.qdd);
        let at_state = AtState {
            q,
            v,
            mass_matrix: &self.data.mass_matrix,
            bias: &self.data.tau,
        };
        Ok(self.work.act(&self.params, model, params, &at_state, tau))
    }

    /// [`LimitGuard::apply`] with the model's dynamics at the measured (q, q̇) already in
    /// `dynamics`: M in `mass_matrix`, its factor in `mass_cholesky`, N = C q̇ + B q̇ + G in
    /// `tau` and q̈ = M⁻¹ (τ_d − N) in `qdd`, as [`forward_dynamics`] at this (q, q̇) under the
    /// torque τ_d = `dynamics_torque` leaves them. q̈_c = M⁻¹ (τ_c − N) is then `dynamics.qdd`
    /// itself where τ_c is τ_d to the bit (no joint was cut to its effort), one solve with that
    /// factor otherwise: the same operations as [`LimitGuard::apply`]'s, so the same torque, bit
    /// for bit. Dynamics at another state give a wrong torque: only the controller, which has
    /// just factored M at this state, calls it.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn apply_at_dynamics(
        &mut self,
        model: &RobotModel,
        params: &ControllerParams,
        q: &[f64],
        v: &[f64],
        dynamics: &RobotData<f64>,
        dynamics_torque: &[f64],
        tau: &mut [f64],
    ) -> GuardAction {
        if !self.params.enabled {
            return GuardAction::silent();
        }
        let n = tau.len();
        cholesky::with_fixed_size!(
            n,
            at_dynamics_sized(self, model, params, q, v, dynamics, dynamics_torque, tau)
        )
    }

    /// [`LimitGuard::apply_at_dynamics`] of an enabled guard with n read at run time.
    #[allow(clippy::too_many_arguments)]
    fn apply_at_dynamics_general(
        &mut self,
        model: &RobotModel,
        params: &ControllerParams,
        q: &[f64],
        v: &[f64],
        dynamics: &RobotData<f64>,
        dynamics_torque: &[f64],
        tau: &mut [f64],
    ) -> GuardAction {
        let same_torque = tau.len() == dynamics_torque.len()
            && tau
                .iter()
                .zip(dynamics_torque)
                .all(|(a, b)| a.to_bits() == b.to_bits());
        let command = &mut self.work.command;
        if same_torque {
            if self
                .params
                .clear_of_envelope(params, q, v, dynamics.qdd.as_slice())
            {
                return GuardAction::silent();
            }
            command.copy_from(&dynamics.qdd);
        } else {
            for i in 0..tau.len() {
                command[i] = tau[i] - dynamics.tau[i];
            }
            cholesky::solve_in_place(&dynamics.mass_cholesky, command);
            if self
                .params
                .clear_of_envelope(params, q, v, command.as_slice())
            {
                return GuardAction::silent();
            }
        }
        let at_state = AtState {
            q,
            v,
            mass_matrix: &dynamics.mass_matrix,
            bias: &dynamics.tau,
        };
        self.work.act(&self.params, model, params, &at_state, tau)
    }
}

/// [`LimitGuard::apply_at_dynamics_general`] for N = 0; for n = N ≥ 1 known when compiled, its
/// operations with q̈_c on the stack (one solve by the factor without the dispatch on n), the
/// silent bound on it and, where that does not hold, [`act_fixed`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn at_dynamics_sized<const N: usize>(
    guard: &mut LimitGuard,
    model: &RobotModel,
    params: &ControllerParams,
    q: &[f64],
    v: &[f64],
    dynamics: &RobotData<f64>,
    dynamics_torque: &[f64],
    tau: &mut [f64],
) -> GuardAction {
    if N == 0 {
        return guard.apply_at_dynamics_general(
            model,
            params,
            q,
            v,
            dynamics,
            dynamics_torque,
            tau,
        );
    }
    let same_torque = dynamics_torque.len() == N
        && tau[..N]
            .iter()
            .zip(dynamics_torque)
            .all(|(a, b)| a.to_bits() == b.to_bits());
    let command = if same_torque {
        array::<N>(dynamics.qdd.as_slice())
    } else {
        let (tau, bias) = (array::<N>(tau), array::<N>(dynamics.tau.as_slice()));
        let mut command: [f64; N] = std::array::from_fn(|i| tau[i] - bias[i]);
        cholesky::solve_slice(
            crate::size::Const::<N>,
            dynamics.mass_cholesky.as_slice(),
            &mut command,
        );
        command
    };
    let g = &guard.params;
    let joints = [
        &params.joint_center[..N],
        &params.joint_limit[..N],
        &g.deceleration[..N],
        &g.speed_limit[..N],
    ];
    if g.joints_clear(params.period, [&q[..N], &v[..N], &command], joints) {
        return GuardAction::silent();
    }
    let state = FixedState::<N>::new(g, params, q, v);
    let at_state = AtState {
        q,
        v,
        mass_matrix: &dynamics.mass_matrix,
        bias: &dynamics.tau,
    };
    act_fixed::<N>(
        &guard.params,
        model,
        params,
        &at_state,
        &state,
        &command,
        tau,
    )
}

/// The measured (q, q̇) and each joint's c, q*, a and v̄ on the stack, for n = N joints.
struct FixedState<const N: usize> {
    q: [f64; N],
    v: [f64; N],
    center: [f64; N],
    limit: [f64; N],
    deceleration: [f64; N],
    speed_limit: [f64; N],
}

impl<const N: usize> FixedState<N> {
    #[inline(always)]
    fn new(g: &LimitGuardParams, params: &ControllerParams, q: &[f64], v: &[f64]) -> Self {
        Self {
            q: array(q),
            v: array(v),
            center: array(&params.joint_center),
            limit: array(&params.joint_limit),
            deceleration: array(&g.deceleration),
            speed_limit: array(&g.speed_limit),
        }
    }
}

/// Relative slack of [`LimitGuardParams::clear_of_envelope`]'s comparisons: far more than the
/// rounding of their own operations (2⁻⁵³ each).
const CLEAR_SLACK: f64 = 1e-12;

impl LimitGuardParams {
    /// Whether no joint can reach its braking band, position or speed, this period: a
    /// sufficient condition for the guard to be silent (every σ_i = 0, so τ = τ_c), without
    /// its shares' divisions, clamps and brakes, for the commanded accelerations `qdd` (n) at the
    /// measured (q, q̇). `false` says only that it does not hold; the guard's full computation
    /// then decides.
    ///
    /// With the shares' own speeds u⁺ (towards each line, and |q̇_i|⁺ for the speed limit) and
    /// distances d, formed by the same floating-point operations: u⁺ + w ≤ √(2 a_i d) gives
    /// u⁺ − ū(d) ≤ −w, so σ = 1 + (u⁺ − ū) / w ≤ 0 after rounding (rounding is monotone, and −w
    /// and −1 are exact); |q̇_i|⁺ + min(w, v̄_i / 2) ≤ v̄_i gives σ_v ≤ 0 likewise. The
    /// comparisons are made with the relative slack [`CLEAR_SLACK`] for their own rounding; a
    /// joint beyond its inner line (a square root of a negative) and NaN anywhere fail them.
    #[inline]
    pub(crate) fn clear_of_envelope(
        &self,
        params: &ControllerParams,
        q: &[f64],
        v: &[f64],
        qdd: &[f64],
    ) -> bool {
        self.joints_clear(
            params.period,
            [q, v, qdd],
            [
                &params.joint_center,
                &params.joint_limit,
                &self.deceleration,
                &self.speed_limit,
            ],
        )
    }

    /// [`LimitGuardParams::clear_of_envelope`] for the control period `period`, (q, q̇, q̈_c)
    /// in `state` and (c, q*, a, v̄) in `joints` (n each).
    #[inline(always)]
    fn joints_clear(&self, period: f64, state: [&[f64]; 3], joints: [&[f64]; 4]) -> bool {
        let ahead = |speed: f64, accel: f64| speed + period * accel.max(0.0);
        let [q, v, qdd] = state;
        let [center, limit, deceleration, speed_limit] = joints;
        let joints = q
            .iter()
            .zip(v)
            .zip(qdd)
            .zip(center)
            .zip(limit)
            .zip(deceleration)
            .zip(speed_limit);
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

impl GuardAction {
    /// Nothing braked, the whole command kept.
    fn silent() -> Self {
        Self {
            command_scale: 1.0,
            ..Self::default()
        }
    }
}

impl Workspace {
    /// The guard on `tau` from q̈_c in `self.command` and the state and dynamics `at_state`: for
    /// n ≤ [`cholesky::FIXED_MAX`] by [`act_fixed`] (one dispatch on n), else by
    /// [`Workspace::act_general`].
    fn act(
        &mut self,
        g: &LimitGuardParams,
        model: &RobotModel,
        params: &ControllerParams,
        at_state: &AtState,
        tau: &mut [f64],
    ) -> GuardAction {
        let n = tau.len();
        cholesky::with_fixed_size!(n, act_sized(self, g, model, params, at_state, tau))
    }

    /// [`Workspace::act`] with n read at run time, on the workspace's buffers.
    fn act_general(
        &mut self,
        g: &LimitGuardParams,
        model: &RobotModel,
        params: &ControllerParams,
        at_state: &AtState,
        tau: &mut [f64],
    ) -> GuardAction {
        let (q, v) = (at_state.q, at_state.v);
        let mut action = GuardAction::silent();
        action.braking = shares(self, g, params, q, v);
        if action.braking == 0 {
            return action;
        }
        // τ = M q̈ + N for (λ, κ): λ the share of the command, κ that of the velocity decay.
        for (settle, &v) in self.settle.iter_mut().zip(v) {
            *settle = settle_acceleration(v, g);
        }
        let fits = |guard: &mut Self, scale: f64, decay: f64| -> bool {
            trial_fits(guard, at_state, model, scale, decay)
        };
        if !fits(self, 1.0, 1.0) {
            // The largest λ that fits with the full decay; failing that, the largest κ at λ = 0.
            // τ is affine in each share, so the largest that fits is where the segment from the
            // trial at share 0 to that at share 1 first meets an effort limit.
            self.trial_end.copy_from(&self.trial);
            let lambda_fits = fits(self, 0.0, 1.0);
            if !lambda_fits {
                self.trial_end.copy_from(&self.trial);
            }
            if lambda_fits || fits(self, 0.0, 0.0) {
                let share = largest_fitting_share(
                    self.trial.as_slice(),
                    self.trial_end.as_slice(),
                    model.effort_limits(),
                );
                let (scale, decay) = shares_of(lambda_fits, share);
                fits(self, scale, decay);
                action.command_scale = scale;
            } else {
                // Outside the domain: the brake with the full decay, cut to the effort limits.
                fits(self, 0.0, 1.0);
                action.command_scale = 0.0;
                action.saturated = true;
            }
        }
        for (i, effort) in model.effort_limits().enumerate() {
            tau[i] = self.trial[i].clamp(-effort, effort);
        }
        action
    }
}

/// (λ, κ) for the share x solved for: (x, 1) where λ is (the command scaled back beside the full
/// decay), (0, x) where κ is (the decay scaled back at λ = 0).
#[inline(always)]
fn shares_of(lambda_fits: bool, share: f64) -> (f64, f64) {
    if lambda_fits {
        (share, 1.0)
    } else {
        (0.0, share)
    }
}

/// −q̇_i / T_s, the velocity decay's acceleration for the joint speed `v`.
#[inline(always)]
fn settle_acceleration(v: f64, g: &LimitGuardParams) -> f64 {
    -v / (SETTLE_BANDS * g.band)
}

/// [`act_fixed`] for N ≥ 1, [`Workspace::act_general`] for N = 0.
#[inline(always)]
fn act_sized<const N: usize>(
    work: &mut Workspace,
    g: &LimitGuardParams,
    model: &RobotModel,
    params: &ControllerParams,
    at_state: &AtState,
    tau: &mut [f64],
) -> GuardAction {
    if N == 0 {
        work.act_general(g, model, params, at_state, tau)
    } else {
        let state = FixedState::new(g, params, at_state.q, at_state.v);
        act_fixed::<N>(
            g,
            model,
            params,
            at_state,
            &state,
            work.command.as_slice(),
            tau,
        )
    }
}

/// A slice's first N entries as an array (one length check).
#[inline(always)]
fn array<const N: usize>(x: &[f64]) -> [f64; N] {
    let mut out = [0.0; N];
    out.copy_from_slice(&x[..N]);
    out
}

/// The guard's shares and what its trials read, for n = N joints on the stack.
struct FixedShares<const N: usize> {
    sigma: [f64; N],
    speeding: [bool; N],
    brake: [f64; N],
    command: [f64; N],
    settle: [f64; N],
    /// M by columns: `mass_matrix[j][i]` = M_ij.
    mass_matrix: [[f64; N]; N],
    bias: [f64; N],
    effort: [f64; N],
}

impl<const N: usize> FixedShares<N> {
    /// The trial τ = M q̈ + N for the shares (λ, κ) = (`scale`, `decay`), as [`trial_fits`]
    /// forms it.
    #[inline(always)]
    fn trial(&self, scale: f64, decay: f64) -> [f64; N] {
        let mut accel = [0.0; N];
        for (i, a) in accel.iter_mut().enumerate() {
            *a = joint_acceleration(
                self.sigma[i],
                self.speeding[i],
                self.brake[i],
                self.command[i],
                self.settle[i],
                scale,
                decay,
            );
        }
        let mut out = self.bias;
        for (column, &x) in self.mass_matrix.iter().zip(&accel) {
            for (o, &m) in out.iter_mut().zip(column) {
                *o += m * x;
            }
        }
        out
    }

    /// Whether `trial` is within every joint's effort limit.
    #[inline(always)]
    fn fits(&self, trial: &[f64; N]) -> bool {
        let mut within = true;
        for (t, &effort) in trial.iter().zip(&self.effort) {
            within &= t.abs() <= effort;
        }
        within
    }
}

/// [`Workspace::act_general`] for n = N ≥ 1 joints known when compiled: the state, q̈_c
/// (`command`), M, N and the effort limits copied onto the stack once, the shares and the trials
/// held in arrays, every loop unrolled and without index checks. The per-joint operations are
/// those of the run-time-size path ([`joint_share`], [`joint_acceleration`], the product
/// column by column), in its order, so the torque is the same, bit for bit.
#[inline(always)]
fn act_fixed<const N: usize>(
    g: &LimitGuardParams,
    model: &RobotModel,
    params: &ControllerParams,
    at_state: &AtState,
    state: &FixedState<N>,
    command: &[f64],
    tau: &mut [f64],
) -> GuardAction {
    let command = array::<N>(command);
    let FixedState {
        q,
        v,
        center,
        limit,
        deceleration,
        speed_limit,
    } = state;
    let mut action = GuardAction::silent();
    let (mut sigma, mut speeding, mut brake) = ([0.0; N], [false; N], [0.0; N]);
    for i in 0..N {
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
        action.braking += (sigma[i] != 0.0) as usize;
    }
    if action.braking == 0 {
        return action;
    }
    let joints = &model.joints[..N];
    let mass_matrix = &at_state.mass_matrix.as_slice()[..N * N];
    let work = FixedShares {
        sigma,
        speeding,
        brake,
        command,
        settle: std::array::from_fn(|i| settle_acceleration(v[i], g)),
        mass_matrix: std::array::from_fn(|j| array(&mass_matrix[j * N..])),
        bias: array(at_state.bias.as_slice()),
        effort: std::array::from_fn(|i| joints[i].limits.effort),
    };
    let mut trial = work.trial(1.0, 1.0);
    if !work.fits(&trial) {
        // As in the run-time-size path.
        let mut trial_end = trial;
        trial = work.trial(0.0, 1.0);
        let lambda_fits = work.fits(&trial);
        if !lambda_fits {
            trial_end = trial;
            trial = work.trial(0.0, 0.0);
        }
        if lambda_fits || work.fits(&trial) {
            let share = largest_fitting_share(&trial, &trial_end, work.effort.iter().copied());
            let (scale, decay) = shares_of(lambda_fits, share);
            trial = work.trial(scale, decay);
            action.command_scale = scale;
        } else {
            trial = work.trial(0.0, 1.0);
            action.command_scale = 0.0;
            action.saturated = true;
        }
    }
    let tau = &mut tau[..N];
    for i in 0..N {
        tau[i] = trial[i].clamp(-work.effort[i], work.effort[i]);
    }
    action
}

/// Joint i's share σ_i (signed: −σ b towards the upper line, +σ b the lower), its brake b_i and
/// whether σ_i is its speed share (see the module doc), at x = q_i − c_i, the range q*_i
/// (`limit`), a_i, q̇_i, q̈_c,i and v̄_i.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn joint_share(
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

/// Each joint's [`joint_share`] into `work`, from q̈_c in `work.command` at the measured (q, q̇),
/// n read at run time; returns the number of joints with σ_i ≠ 0.
fn shares(
    work: &mut Workspace,
    g: &LimitGuardParams,
    params: &ControllerParams,
    q: &[f64],
    v: &[f64],
) -> usize {
    let n = work.sigma.len();
    let (q, v, command) = (&q[..n], &v[..n], &work.command.as_slice()[..n]);
    let (center, limit) = (&params.joint_center[..n], &params.joint_limit[..n]);
    let (deceleration, speed_limit) = (&g.deceleration[..n], &g.speed_limit[..n]);
    let (sigma, brake) = (&mut work.sigma[..n], &mut work.brake[..n]);
    let speeding = &mut work.speeding[..n];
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

/// The trial τ = M q̈ + N for the shares (λ, κ) = (`scale`, `decay`) into `work.trial`; whether
/// it is within every joint's effort limit. n read at run time.
fn trial_fits(
    work: &mut Workspace,
    at_state: &AtState,
    model: &RobotModel,
    scale: f64,
    decay: f64,
) -> bool {
    let n = work.sigma.len();
    let (sigma, speeding, brake) = (&work.sigma[..n], &work.speeding[..n], &work.brake[..n]);
    let (command, settle) = (&work.command.as_slice()[..n], &work.settle[..n]);
    let accel = &mut work.accel.as_mut_slice()[..n];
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
    let trial = &mut work.trial.as_mut_slice()[..n];
    mass_times_plus_bias(at_state, accel, trial);
    let joints = &model.joints[..n];
    let mut within = true;
    for i in 0..n {
        within &= trial[i].abs() <= joints[i].limits.effort;
    }
    within
}

/// τ = N + M q̈ into `out` (n) for the accelerations `accel` (n), with M and N of `at_state`: the
/// operations of nalgebra's `gemv(1, M, q̈, 1)` on N (column by column, τ_i ← M_ij q̈_j + τ_i, a
/// sum of two, so in either order; the products by 1 exact), so the same bits, on the
/// column-major storage without its checks.
fn mass_times_plus_bias(at_state: &AtState, accel: &[f64], out: &mut [f64]) {
    let n = out.len();
    let (mass_matrix, out) = (&at_state.mass_matrix.as_slice()[..n * n], &mut out[..n]);
    out.copy_from_slice(&at_state.bias.as_slice()[..n]);
    for j in 0..n {
        let x = accel[j];
        for i in 0..n {
            out[i] += mass_matrix[i + j * n] * x;
        }
    }
}
/// Most the guard asks of a joint's brake, in multiples of its a_i: twice what the default a_i
/// keeps in reserve.
pub const MAX_BRAKE_FACTOR: f64 = 2.0;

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

/// σ_v of the module doc for a speed `u` (its size) against the speed limit `limit`: the band
/// is a_i T_w wide, at most half the limit (so that a joint at rest is never braked).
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

/// σ of the module doc for a distance `d` to the inner line and a speed `u` towards it.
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

/// Bounds (M̄_ii, Ḡ_i) of each joint's diagonal inertia and gravity torque over every pose.
///
/// For a revolute joint i, body k ≥ i has its centre of mass within
/// r_ik = Σ_{l=i+1..k} |p_l| + |c_k| of joint i's origin (p_l the joint origins' translations,
/// c_k the body's centre of mass in its frame; a prismatic joint l between them adds its largest
/// |limit|), hence within r_ik of joint i's axis, and
///
///   M_ii = armature_i + Σ_k (a_iᵀ I_k a_i + m_k ρ_ik²) ≤ armature_i + Σ_k (tr I_k + m_k r_ik²),
///   |G_i| = |Σ_k m_k (a_i × ρ_ik) · g| ≤ |g| Σ_k m_k r_ik,
///
/// (tr I_k ≥ the largest eigenvalue of a positive semi-definite inertia). For a prismatic joint
/// M_ii = armature_i + Σ_k m_k and |G_i| ≤ |g| Σ_k m_k.
pub fn diagonal_inertia_bound(model: &RobotModel) -> Vec<(f64, f64)> {
    let n = model.dof();
    let g = model.gravity.norm();
    (0..n)
        .map(|i| {
            let joint = &model.joints[i];
            let mut inertia = joint.armature;
            let mut gravity = 0.0;
            let mut path = 0.0;
            for k in i..n {
                let body = &model.joints[k];
                if k > i {
                    path += body.origin.translation.vector.norm();
                    if matches!(body.kind, JointKind::Prismatic) {
                        path += body.limits.lower.abs().max(body.limits.upper.abs());
                    }
                }
                let m = body.body.mass;
                match joint.kind {
                    JointKind::Prismatic => {
                        inertia += m;
                        gravity += g * m;
                    }
                    JointKind::Revolute { .. } => {
                        let r = path + body.body.com.norm();
                        inertia += body.body.inertia.trace() + m * r * r;
                        gravity += g * m * r;
                    }
                }
            }
            (inertia.max(f64::MIN_POSITIVE), gravity)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robots::{paper_slave, uniform_chain};

    /// States across the range, at rest and moving towards and away from the limits, and
    /// torques from gentle to the effort limits: silent, braking, scaled-back and saturated ticks.
    fn cases(n: usize, limit: f64) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let mut cases = Vec::new();
        for k in 0..64 {
            let phase = k as f64 * 0.77;
            let reach = limit * (0.5 + 0.5 * ((k % 8) as f64 / 7.0));
            let q = (0..n).map(|i| reach * (phase + i as f64).sin()).collect();
            let speed = [0.0, 0.5, 2.0, 6.0][k % 4];
            let v = (0..n)
                .map(|i| speed * (1.3 * phase - i as f64).cos())
                .collect();
            let push = [0.1, 1.0, 5.0, 30.0][(k / 4) % 4];
            let tau = (0..n)
                .map(|i| push * (0.4 * phase + 2.0 * i as f64).cos())
                .collect();
            cases.push((q, v, tau));
        }
        cases
    }

    /// The guard on the closed loop's dynamics (M, its factor and N at the measured state,
    /// computed there under another torque) gives the torque of the guard with its own forward
    /// dynamics, bit for bit, on every path of the guard.
    #[test]
    fn the_guard_on_the_closed_loops_dynamics_is_the_guard_on_its_own() {
        for model in [paper_slave(), uniform_chain(7), uniform_chain(9)] {
            let n = model.dof();
            let params = ControllerParams::paper(n);
            let guard_params = LimitGuardParams::for_model(&model, &params);
            let mut own = LimitGuard::new(&model, guard_params.clone());
            let mut shared = LimitGuard::new(&model, guard_params);
            let mut closed_loop = RobotData::new(&model);
            let (mut braked, mut scaled) = (0, 0);
            let (mut cut_braked, mut whole_braked) = (0, 0);
            for (q, v, command) in cases(n, params.joint_limit[0]) {
                let effort: Vec<f64> = model.effort_limits().collect();
                let tau: Vec<f64> = command
                    .iter()
                    .zip(&effort)
                    .map(|(t, e)| t.clamp(-e, *e))
                    .collect();
                // The closed loop's torque is the uncut command, not the guard's input.
                forward_dynamics(&model, &mut closed_loop, &q, &v, &command).unwrap();
                let (mut expected, mut got) = (tau.clone(), tau.clone());
                let a = own.apply(&model, &params, &q, &v, &mut expected).unwrap();
                let b = shared.apply_at_dynamics(
                    &model,
                    &params,
                    &q,
                    &v,
                    &closed_loop,
                    &command,
                    &mut got,
                );
                assert_eq!(a, b, "n = {n}, q = {q:?}, v = {v:?}");
                assert_eq!(expected, got, "n = {n}, q = {q:?}, v = {v:?}");
                braked += (a.braking > 0) as usize;
                scaled += (a.command_scale < 1.0) as usize;
                // q̈ under the closed loop's torque serves where the guard's input is that torque.
                let cut = tau != command;
                (cut_braked, whole_braked) = (
                    cut_braked + (cut && a.braking > 0) as usize,
                    whole_braked + (!cut && a.braking > 0) as usize,
                );
            }
            // The cases reach the brake and the scaled-back command, where M and N enter, with
            // the command cut to the effort limits and whole.
            assert!(
                braked >= 10 && scaled >= 3 && cut_braked >= 3 && whole_braked >= 3,
                "n = {n}: {braked} braked ({cut_braked} cut, {whole_braked} whole), {scaled} scaled"
            );
        }
    }

    /// The bound that proves the guard silent holds only where the guard's own shares are all
    /// zero: wherever it holds, the full computation brakes no joint and leaves τ as it was, bit
    /// for bit. The states sweep each joint up to and past its envelope (position and speed),
    /// with commanded accelerations of either sign, so that the bound both holds and fails.
    #[test]
    fn the_bound_that_proves_the_guard_silent_holds_only_where_it_is_silent() {
        for model in [paper_slave(), uniform_chain(7)] {
            let n = model.dof();
            let params = ControllerParams::paper(n);
            let mut g = LimitGuardParams::for_model(&model, &params);
            // A finite speed limit within reach of the sweep, so that σ_v is exercised too.
            g.speed_limit = vec![3.0; n];
            let mut guard = LimitGuard::new(&model, g.clone());
            let (mass_matrix, bias) = (DMatrix::identity(n, n), DVector::zeros(n));
            let (mut proven, mut braked, mut silent_unproven) = (0, 0, 0);
            for k in 0..4000 {
                let phase = k as f64 * 0.618;
                // One joint swept up to and past its envelope, the others well inside it.
                let active = k % n;
                let sweep = |i: usize, far: f64, near: f64| if i == active { far } else { near };
                let q: Vec<f64> = (0..n)
                    .map(|i| {
                        let side = (1.7 * phase - i as f64).cos();
                        let depth = 0.2 + 0.85 * (phase + i as f64).sin().abs();
                        let reach =
                            params.joint_limit[i] * sweep(i, depth * side.signum(), 0.3 * side);
                        params.joint_center[i] + reach
                    })
                    .collect();
                let speed = [0.0, 0.3, 1.0, 2.5, 4.0][(k / n) % 5];
                let v: Vec<f64> = (0..n)
                    .map(|i| sweep(i, speed, 0.1) * (2.3 * phase + i as f64).sin())
                    .collect();
                let push = [0.0, 1.0, 30.0, 300.0][(k / (5 * n)) % 4];
                let qdd: Vec<f64> = (0..n)
                    .map(|i| sweep(i, push, 1.0) * (0.7 * phase - 3.0 * i as f64).cos())
                    .collect();
                let clear = g.clear_of_envelope(&params, &q, &v, &qdd);
                let tau: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64 + phase).sin()).collect();
                let mut got = tau.clone();
                guard.work.command.copy_from_slice(&qdd);
                let at_state = AtState {
                    q: &q,
                    v: &v,
                    mass_matrix: &mass_matrix,
                    bias: &bias,
                };
                let action = guard.work.act(&g, &model, &params, &at_state, &mut got);
                if clear {
                    proven += 1;
                    assert_eq!(
                        action,
                        GuardAction::silent(),
                        "q = {q:?}, v = {v:?}, q̈ = {qdd:?}"
                    );
                    assert_eq!(got, tau);
                }
                braked += (action.braking > 0) as usize;
                silent_unproven += (!clear && action.braking == 0) as usize;
            }
            // The sweep reaches both sides of the bound and of the guard's own decision.
            assert!(
                proven > 200 && braked > 200 && silent_unproven > 0,
                "n = {n}: {proven} proven silent, {braked} braked, {silent_unproven} silent unproven"
            );
        }
    }

    /// The guard with the chain's size known when compiled gives the torque and the action of
    /// the guard with the size read at run time, bit for bit, on silent, braking, scaled-back
    /// (the command, and at λ = 0 the decay) and saturated ticks.
    #[test]
    fn the_fixed_size_guard_is_the_run_time_size_guard() {
        fn compare<const N: usize>(model: &RobotModel) -> [usize; 4] {
            let params = ControllerParams::paper(N);
            let g = LimitGuardParams::for_model(model, &params);
            let mut general = LimitGuard::new(model, g.clone());
            let mut data = RobotData::new(model);
            // Braked, λ < 1, κ < 1 at λ = 0, saturated.
            let mut paths = [0; 4];
            let fast = cases(N, params.joint_limit[0])
                .into_iter()
                .map(|(q, v, tau)| {
                    let v = v.iter().map(|v| 5.0 * v).collect();
                    (q, v, tau.iter().map(|t| 10.0 * t).collect())
                });
            for (q, v, tau) in cases(N, params.joint_limit[0]).into_iter().chain(fast) {
                forward_dynamics(model, &mut data, &q, &v, &tau).unwrap();
                let at_state = AtState {
                    q: &q,
                    v: &v,
                    mass_matrix: &data.mass_matrix,
                    bias: &data.tau,
                };
                general.work.command.copy_from(&data.qdd);
                let (mut fixed_tau, mut general_tau) = (tau.clone(), tau.clone());
                let command = data.qdd.as_slice();
                let state = FixedState::new(&g, &params, &q, &v);
                let a = act_fixed::<N>(
                    &g,
                    model,
                    &params,
                    &at_state,
                    &state,
                    command,
                    &mut fixed_tau,
                );
                let b = general
                    .work
                    .act_general(&g, model, &params, &at_state, &mut general_tau);
                let bits = |x: &[f64]| x.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(a, b, "q = {q:?}, v = {v:?}, τ = {tau:?}");
                assert_eq!(bits(&fixed_tau), bits(&general_tau), "q = {q:?}, v = {v:?}");
                // The whole guard on the closed loop's dynamics, under the command cut to the
                // effort limits (one more solve) and whole.
                let effort: Vec<f64> = model.effort_limits().collect();
                let cut: Vec<f64> = tau
                    .iter()
                    .zip(&effort)
                    .map(|(t, e)| t.clamp(-e, *e))
                    .collect();
                for input in [&cut, &tau] {
                    let (mut fixed_tau, mut general_tau) = (input.clone(), input.clone());
                    let (q, v) = (q.as_slice(), v.as_slice());
                    let (a, b) = (
                        general.apply_at_dynamics(
                            model,
                            &params,
                            q,
                            v,
                            &data,
                            &tau,
                            &mut fixed_tau,
                        ),
                        general.apply_at_dynamics_general(
                            model,
                            &params,
                            q,
                            v,
                            &data,
                            &tau,
                            &mut general_tau,
                        ),
                    );
                    assert_eq!(a, b, "q = {q:?}, v = {v:?}, τ = {input:?}");
                    assert_eq!(bits(&fixed_tau), bits(&general_tau), "q = {q:?}, v = {v:?}");
                }
                paths[0] += (a.braking > 0) as usize;
                paths[1] += (a.command_scale > 0.0 && a.command_scale < 1.0) as usize;
                paths[2] += (a.braking > 0 && a.command_scale == 0.0 && !a.saturated) as usize;
                paths[3] += a.saturated as usize;
            }
            paths
        }
        let paper = compare::<3>(&paper_slave());
        let seven = compare::<7>(&uniform_chain(7));
        for (n, paths) in [(3, paper), (7, seven)] {
            assert!(paths[0] > 10 && paths[1] > 3, "n = {n}: {paths:?}");
        }
        let both = |k: usize| paper[k] + seven[k];
        assert!(both(2) > 0 && both(3) > 0, "{paper:?}, {seven:?}");
    }

    /// Each joint's share, brake and speed flag are those of the guard's first formulation (its
    /// clamps, NaN checks and signum, kept here as written), bit for bit, over distances and
    /// speeds on either side of zero and of the bands, for ±0, NaN and infinite inputs.
    #[test]
    fn the_joint_shares_are_those_of_the_clamps_and_nan_checks() {
        fn braking_deceleration(d: f64, u: f64, a: f64) -> f64 {
            if u <= 0.0 {
                a
            } else if d <= 0.0 {
                MAX_BRAKE_FACTOR * a
            } else {
                (u * u / (2.0 * d)).clamp(a, MAX_BRAKE_FACTOR * a)
            }
        }
        fn fraction(sigma: f64) -> f64 {
            if sigma.is_nan() {
                1.0
            } else {
                sigma.clamp(0.0, 1.0)
            }
        }
        let share = |g: &LimitGuardParams, x: f64, limit: f64, a: f64, v: f64, qdd: f64| {
            let (period, speed_limit) = (0.002, 3.0);
            let ahead = |speed: f64, accel: f64| speed + period * accel.max(0.0);
            let reach = limit - g.margin;
            let width = a * g.band;
            let brake_fraction =
                |d: f64, u: f64| fraction(1.0 + (u - (2.0 * a * d.max(0.0)).sqrt()) / width);
            let upper = brake_fraction(reach - x, ahead(v, qdd));
            let lower = brake_fraction(reach + x, ahead(-v, -qdd));
            let (sigma, brake) = if upper >= lower {
                (-upper, braking_deceleration(reach - x, v, a))
            } else {
                (lower, braking_deceleration(reach + x, -v, a))
            };
            let towards = v.signum();
            let u = ahead(v.abs(), towards * qdd);
            let fast = fraction(1.0 + (u - speed_limit) / width.min(0.5 * speed_limit));
            let got = joint_share(g, period, x, limit, a, v, qdd, speed_limit);
            let expected = if fast > sigma.abs() {
                (-towards * fast, a, true)
            } else {
                (sigma, brake, false)
            };
            (got, expected)
        };
        let model = paper_slave();
        let params = ControllerParams::paper(3);
        let g = LimitGuardParams::for_model(&model, &params);
        let odd = [0.0, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        let positions = (-40..=40).map(|k| k as f64 * 0.05).chain(odd);
        let (mut braked, mut fast, mut above) = (0, 0, 0);
        for x in positions {
            for v in (-12..=12).map(|k| k as f64 * 0.4).chain(odd) {
                let accelerations = [0.0, -0.0, 3.0, -40.0, 900.0, -1600.0, 1600.0, -5000.0];
                // Hard brakes too, so that the speed share leads far from the lines, and with a
                // band a T_w beyond half the speed limit.
                for (qdd, a) in accelerations
                    .into_iter()
                    .chain([f64::NAN])
                    .flat_map(|qdd| [(qdd, 0.3 + x.abs().min(5.0)), (qdd, 40.0), (qdd, 400.0)])
                {
                    let ((s, b, f), (s0, b0, f0)) = share(&g, x, 1.5, a, v, qdd);
                    let same =
                        |x: f64, y: f64| x.to_bits() == y.to_bits() || x.is_nan() && y.is_nan();
                    assert!(
                        same(s, s0) && same(b, b0) && f == f0,
                        "x = {x}, v = {v}, q̈ = {qdd}: {:?} against {:?}",
                        (s, b, f),
                        (s0, b0, f0)
                    );
                    braked += (s != 0.0) as usize;
                    fast += f as usize;
                    above += (b > a) as usize;
                }
            }
        }
        // The grid reaches the brake, the speed share and the brake above the parabola.
        assert!(
            braked > 1000 && fast > 100 && above > 100,
            "{braked}, {fast}, {above}"
        );
    }

    /// The largest fitting share is that of `f64::min` as first written, bit for bit, for
    /// segments that start at, inside and beyond the limits, moving either way or not at all,
    /// with NaN and infinite torques.
    #[test]
    fn the_largest_fitting_share_is_that_of_f64_min() {
        fn with_min(start: &[f64], end: &[f64], effort: &[f64]) -> f64 {
            let mut share = 1.0_f64;
            for ((&t0, &t1), &effort) in start.iter().zip(end).zip(effort) {
                let slope = t1 - t0;
                if slope > 0.0 {
                    share = share.min((effort - t0) / slope);
                } else if slope < 0.0 {
                    share = share.min((-effort - t0) / slope);
                }
            }
            share.clamp(0.0, 1.0)
        }
        let effort = [10.0, 4.0, f64::INFINITY];
        let values = [
            -10.0,
            10.0,
            -4.0,
            4.0,
            0.0,
            -0.0,
            3.7,
            -25.0,
            12.0,
            f64::NAN,
            f64::INFINITY,
        ];
        let mut inside = 0;
        for (k, &a) in values.iter().enumerate() {
            for (l, &b) in values.iter().enumerate() {
                for &c in &values {
                    let start = [a, values[(k + 3) % values.len()], c];
                    let end = [b, values[(l + 5) % values.len()], a];
                    let got = largest_fitting_share(&start, &end, effort.iter().copied());
                    let expected = with_min(&start, &end, &effort);
                    assert_eq!(got.to_bits(), expected.to_bits(), "{start:?} → {end:?}");
                    inside += (got > 0.0 && got < 1.0) as usize;
                }
            }
        }
        assert!(inside > 50, "{inside} shares strictly between 0 and 1");
    }

    /// τ = N + M q̈ by the guard's own loop is nalgebra's `gemv` on N, bit for bit.
    #[test]
    fn the_guards_mass_times_acceleration_is_nalgebras_gemv_bit_for_bit() {
        for n in 1..=9 {
            for k in 0..20 {
                let phase = 0.7 * k as f64 + n as f64;
                let mass_matrix =
                    DMatrix::from_fn(n, n, |i, j| (phase + 1.3 * i as f64 - 0.7 * j as f64).sin());
                let bias = DVector::from_fn(n, |i, _| 10.0 * (phase * i as f64).cos());
                let accel = DVector::from_fn(n, |i, _| 300.0 * (2.0 * phase - i as f64).sin());
                let mut expected = bias.clone();
                expected.gemv(1.0, &mass_matrix, &accel, 1.0);
                let at_state = AtState {
                    q: &[],
                    v: &[],
                    mass_matrix: &mass_matrix,
                    bias: &bias,
                };
                let mut got = vec![f64::NAN; n];
                mass_times_plus_bias(&at_state, accel.as_slice(), &mut got);
                assert_eq!(got, expected.as_slice(), "n = {n}, k = {k}");
            }
        }
    }

    /// Where the guard scales the command (or, at λ = 0, the velocity decay) back, it takes
    /// away no more than the effort limits need: the share kept is the largest that fits, so
    /// that some joint's torque is at its effort limit.
    #[test]
    fn the_guard_scales_back_only_until_a_joint_reaches_its_effort_limit() {
        for model in [paper_slave(), uniform_chain(7)] {
            let n = model.dof();
            let params = ControllerParams::paper(n);
            let mut guard = LimitGuard::new(&model, LimitGuardParams::for_model(&model, &params));
            let effort: Vec<f64> = model.effort_limits().collect();
            let mut scaled = 0;
            for (q, v, command) in cases(n, params.joint_limit[0]) {
                let mut tau: Vec<f64> = command
                    .iter()
                    .zip(&effort)
                    .map(|(t, e)| t.clamp(-e, *e))
                    .collect();
                let action = guard.apply(&model, &params, &q, &v, &mut tau).unwrap();
                if action.braking == 0 || action.command_scale == 1.0 || action.saturated {
                    continue;
                }
                scaled += 1;
                let closest = tau
                    .iter()
                    .zip(&effort)
                    .map(|(t, e)| (e - t.abs()) / e)
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    closest <= 1e-12,
                    "n = {n}, λ = {}: every joint {closest:.3e} of its effort below the limit, \
                     q = {q:?}, v = {v:?}",
                    action.command_scale
                );
            }
            assert!(scaled >= 3, "n = {n}: {scaled} scaled ticks");
        }
    }
}
