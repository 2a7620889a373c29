//! The paper's synchronization controller (section 4).
//!
//! τ = Jᵀ(q) F_PID + τ_O (eq 4): a Cartesian PID on the master/slave tool error (eq 5-7) mapped
//! through the Jacobian transpose, plus an optimal term τ_O found on-line by the gradient flow
//! τ̇_O = −Γ (∇_τO I_a)ᵀ (eq 11), with the state sensitivities S = ∂ξ/∂τ_O (eq 13) integrated
//! beside the closed loop ξ = [q, q̇, q_I] (eq 8).
//!
//! - [`ControllerParams`]: gains, Γ, α, ρ, μ, q*, period and the master map (constant).
//! - [`ClosedLoop`]: the closed-loop model f(ξ, τ_O), its linearization and the rates
//!   Ṡ = A S + B along S, by forward-mode AD.
//! - [`SensitivityIntegrator`]: the A-stable steps of Ṡ = A S + B (implicit–explicit, or implicit
//!   trapezoid).
//! - [`objective`]: I_a of eq (21) generic over the scalar.
//! - [`Controller`]: one object with parameters, state and preallocated workspaces; its
//!   [`Controller::step`] allocates nothing.

mod closed_loop;
mod controller;
mod linalg;
mod master_map;
pub mod objective;
mod obstacle;
mod params;
mod sensitivity;

pub use closed_loop::{
    ClosedLoop, Linearization, SensitivityRates, DERIVATIVE_CHUNK, SENSITIVITY_CHUNK,
};
pub use controller::{Controller, ControllerState, StepError, StepInput, StepReport};
pub use master_map::{MasterMap, VelocityEstimator};
pub use obstacle::{segment_distance, ObstacleObservation};
pub use params::{ControllerParams, ObstacleDistance, ParamError, SensitivityScheme};
pub use sensitivity::SensitivityIntegrator;
