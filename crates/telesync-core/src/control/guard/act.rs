//! Acting: the [`LimitGuard`] with its workspace, its two entries (its own forward dynamics, or
//! the closed loop's), the size n dispatched once at each, and the one body behind them: q̈_c,
//! the bound that proves the guard silent, the shares and the search for the largest (λ, κ)
//! whose τ = M q̈ + N fits the effort limits.

use nalgebra::allocator::Allocator;
use nalgebra::{Const, DMatrix, DefaultAllocator, Dim, Dyn, OVector};

use super::envelope::{largest_fitting_share, shares_of, AtState, Shares};
use super::LimitGuardParams;
use crate::control::ControllerParams;
use crate::dynamics::forward_dynamics;
use crate::{cholesky, ModelError, RobotData, RobotModel};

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

impl GuardAction {
    /// Nothing braked, the whole command kept.
    pub(super) fn silent() -> Self {
        Self {
            command_scale: 1.0,
            ..Self::default()
        }
    }
}

/// The guard with its preallocated workspace.
#[derive(Debug, Clone)]
pub struct LimitGuard {
    pub params: LimitGuardParams,
    /// The forward dynamics of [`LimitGuard::apply`] (unused by [`LimitGuard::apply_at_dynamics`]).
    data: RobotData<f64>,
    /// The shares of chains longer than [`cholesky::FIXED_MAX`] (shorter ones hold theirs on
    /// the stack).
    work: Shares<Dyn>,
}

/// Where q̈_c = M⁻¹ (τ_c − N) comes from: `dynamics` (M, its factor, N and q̈ at the measured
/// state) computed under `torque`, or under τ_c itself where `torque` is `None`.
#[derive(Clone, Copy)]
pub(super) struct Dynamics<'a> {
    pub data: &'a RobotData<f64>,
    pub torque: Option<&'a [f64]>,
}

impl LimitGuard {
    pub fn new(model: &RobotModel, params: LimitGuardParams) -> Self {
        Self {
            params,
            data: RobotData::new(model),
            work: Shares::zeros(Dyn(model.dof())),
        }
    }

    /// Applies the guard to the commanded torque `tau` (n, within the effort limits) at the
    /// measured (q, q̇), in place (`docs/guard.md`), with its own forward dynamics at (q, q̇).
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
        let dynamics = Dynamics {
            data: &self.data,
            torque: None,
        };
        let (g, work, n) = (&self.params, &mut self.work, tau.len());
        Ok(crate::size::with_fixed_size!(
            n,
            guard_sized(work, g, model, params, q, v, dynamics, tau)
        ))
    }

    /// [`LimitGuard::apply`] with the model's dynamics at the measured (q, q̇) already in
    /// `dynamics`: M in `mass_matrix`, its factor in `mass_cholesky`, N = C q̇ + B q̇ + G in
    /// `tau` and q̈ = M⁻¹ (τ_d − N) in `qdd`, as [`forward_dynamics`] at this (q, q̇) under the
    /// torque τ_d = `dynamics_torque` leaves them. q̈_c = M⁻¹ (τ_c − N) is then `dynamics.qdd`
    /// itself where τ_c is τ_d to the bit (no joint was cut to its effort), one solve with that
    /// factor otherwise: the operations of [`LimitGuard::apply`], so its torque, bit for bit.
    /// Dynamics at another state give a wrong torque: only the controller, which has just
    /// factored M at this state, calls it.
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
        let dynamics = Dynamics {
            data: dynamics,
            torque: Some(dynamics_torque),
        };
        let (g, work, n) = (&self.params, &mut self.work, tau.len());
        crate::size::with_fixed_size!(n, guard_sized(work, g, model, params, q, v, dynamics, tau))
    }
}

/// The guard of an enabled [`LimitGuard`] for n = N ≥ 1 joints known when compiled, on shares
/// on the stack; for N = 0, n read at run time, on the workspace's shares `work`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn guard_sized<const N: usize>(
    work: &mut Shares<Dyn>,
    g: &LimitGuardParams,
    model: &RobotModel,
    params: &ControllerParams,
    q: &[f64],
    v: &[f64],
    dynamics: Dynamics,
    tau: &mut [f64],
) -> GuardAction {
    let at_state = AtState {
        q,
        v,
        mass_matrix: &dynamics.data.mass_matrix,
        bias: &dynamics.data.tau,
    };
    if N == 0 {
        guard(work, g, model, params, &at_state, dynamics, tau)
    } else {
        let mut shares = Shares::zeros(Const::<N>);
        guard(&mut shares, g, model, params, &at_state, dynamics, tau)
    }
}

/// The sizes the guard runs on: a solve by the Cholesky factor of M for each.
pub(super) trait GuardDim: Dim
where
    DefaultAllocator: Allocator<Self>,
{
    /// x ← M⁻¹ x with L Lᵀ = M in the lower triangle of `factor`.
    fn solve(factor: &DMatrix<f64>, x: &mut OVector<f64, Self>);
}

impl<const N: usize> GuardDim for Const<N> {
    #[inline(always)]
    fn solve(factor: &DMatrix<f64>, x: &mut OVector<f64, Self>) {
        cholesky::solve_slice(crate::size::Const::<N>, factor.as_slice(), x.as_mut_slice());
    }
}

impl GuardDim for Dyn {
    #[inline(always)]
    fn solve(factor: &DMatrix<f64>, x: &mut OVector<f64, Self>) {
        cholesky::solve_in_place(factor, x);
    }
}

/// The guard on `tau` (n = D, within the effort limits) at `at_state`: q̈_c from `dynamics`,
/// silent where the bound [`LimitGuardParams::clear_of_envelope`] holds, else [`act`].
#[inline(always)]
pub(super) fn guard<D: GuardDim>(
    shares: &mut Shares<D>,
    g: &LimitGuardParams,
    model: &RobotModel,
    params: &ControllerParams,
    at_state: &AtState,
    dynamics: Dynamics,
    tau: &mut [f64],
) -> GuardAction
where
    DefaultAllocator: Allocator<D>,
{
    let n = shares.len();
    let same_torque = dynamics.torque.is_none_or(|torque| {
        torque.len() == n
            && tau[..n]
                .iter()
                .zip(torque)
                .all(|(a, b)| a.to_bits() == b.to_bits())
    });
    let command = shares.command.as_mut_slice();
    if same_torque {
        command.copy_from_slice(&dynamics.data.qdd.as_slice()[..n]);
    } else {
        let (tau, bias) = (&tau[..n], &dynamics.data.tau.as_slice()[..n]);
        for i in 0..n {
            command[i] = tau[i] - bias[i];
        }
        D::solve(&dynamics.data.mass_cholesky, &mut shares.command);
    }
    if g.clear_of_envelope(params, at_state.q, at_state.v, shares.command.as_slice()) {
        return GuardAction::silent();
    }
    act(shares, g, model, params, at_state, tau)
}

/// The guard on `tau` from q̈_c in `shares.command` at `at_state` (`docs/guard.md`): each joint's
/// share; where some σ_i ≠ 0, the trial τ = M q̈ + N of the largest (λ, κ) that fits the effort
/// limits (λ with the full decay, else κ at λ = 0; else the brake with the full decay, cut to
/// the effort limits, and reported saturated).
#[inline(always)]
pub(super) fn act<D: Dim>(
    shares: &mut Shares<D>,
    g: &LimitGuardParams,
    model: &RobotModel,
    params: &ControllerParams,
    at_state: &AtState,
    tau: &mut [f64],
) -> GuardAction
where
    DefaultAllocator: Allocator<D>,
{
    let mut action = GuardAction::silent();
    action.braking = shares.shares(g, params, at_state.q, at_state.v);
    if action.braking == 0 {
        return action;
    }
    shares.prepare_trials(g, model, at_state.v);
    if !shares.trial_fits(at_state, 1.0, 1.0) {
        // τ is affine in each share, so the largest that fits is where the segment from the
        // trial at share 0 to that at share 1 first meets an effort limit.
        shares.trial_end.copy_from(&shares.trial);
        let lambda_fits = shares.trial_fits(at_state, 0.0, 1.0);
        if !lambda_fits {
            shares.trial_end.copy_from(&shares.trial);
        }
        if lambda_fits || shares.trial_fits(at_state, 0.0, 0.0) {
            let share = largest_fitting_share(
                shares.trial.as_slice(),
                shares.trial_end.as_slice(),
                shares.effort.iter().copied(),
            );
            let (scale, decay) = shares_of(lambda_fits, share);
            shares.trial_fits(at_state, scale, decay);
            action.command_scale = scale;
        } else {
            // Outside the domain: the brake with the full decay, cut to the effort limits.
            shares.trial_fits(at_state, 0.0, 1.0);
            action.command_scale = 0.0;
            action.saturated = true;
        }
    }
    let n = shares.len();
    let (trial, effort, tau) = (
        shares.trial.as_slice(),
        shares.effort.as_slice(),
        &mut tau[..n],
    );
    for i in 0..n {
        tau[i] = trial[i].clamp(-effort[i], effort[i]);
    }
    action
}
