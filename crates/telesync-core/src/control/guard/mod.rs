//! The joint-limit guard: a braking envelope on each joint that acts on the torque sent, within
//! the effort limits, so that no joint reaches its limit whatever the PID and the optimal term
//! ask. The derivation, its domain and why the sensitivities leave it out: `docs/guard.md`.
//!
//! Joint i has the range c_i ± q*_i and stops at the inner line q*_i − δ. At a distance d from a
//! line and a speed u towards it, u⁺ = u + T max(±q̈_c,i, 0) one control period T on under the
//! commanded acceleration q̈_c = M⁻¹(τ_c − N), it gets the larger of the shares
//!
//!   σ_i = clamp(1 + (u⁺ − √(2 a_i max(d, 0))) / (a_i T_w), 0, 1),
//!   σ_v,i = clamp(1 + (|q̇_i|⁺ − v̄_i) / min(a_i T_w, v̄_i / 2), 0, 1).
//!
//! Where every share is zero, τ = τ_c, untouched. Elsewhere τ = M q̈ + N for
//!
//!   q̈_i = (1 − σ_i) (λ q̈_c,i + (1 − λ) κ (−q̇_i / T_s)) ∓ σ_i b_i,   b_i = clamp(u² / 2d, a_i, 2 a_i),
//!
//! (∓: towards the inside) with λ the largest share of the command, and at λ = 0 κ the largest
//! share of the velocity decay, for which τ is within the effort limits; a brake that does not
//! fit even then is cut to them and reported saturated ([`GuardAction`]).
//!
//! - [`LimitGuardParams`] (`params.rs`): a_i, δ, T_w and v̄, sized from the model.
//! - `envelope.rs`: the shares, the brakes, the trials and the bound that proves the guard silent.
//! - [`LimitGuard`] (`act.rs`): the guard with its workspace; n is dispatched once at each entry.

mod act;
mod envelope;
mod params;
#[cfg(test)]
mod tests;

pub use act::{GuardAction, LimitGuard};
pub use params::{brake_torques, diagonal_inertia_bound, LimitGuardParams};
