//! The paper's synchronization controller (section 4).
//!
//! τ = Jᵀ(q) F_PID + τ_O (eq 4): a Cartesian PID on the master/slave tool error (eq 5-7) mapped
//! through the Jacobian transpose, plus an optimal term τ_O found on-line by the gradient flow
//! τ̇_O = −Γ (∇_τO I_a)ᵀ (eq 11), with the state sensitivities S = ∂ξ/∂τ_O (eq 13) integrated
//! beside the closed loop ξ = [q, q̇, q_I] (eq 8). Not in the paper: an optional joint damping
//! −K_N N(q) q̇ in the task's null space (`null_space.rs`), for redundant slaves whose null space
//! nothing else holds; it is part of the closed-loop model the sensitivities are integrated on.
//!
//! - [`ControllerParams`]: gains, Γ, α, ρ, μ, q*, period and the master map (constant).
//! - [`ClosedLoop`]: the closed-loop model f(ξ, τ_O), its linearization and the rates
//!   Ṡ = A S + B along S, by forward-mode AD.
//! - [`analysis::SensitivityIntegrator`]: the A-stable steps of Ṡ = A S + B (implicit–explicit, or implicit
//!   trapezoid).
//! - [`objective`]: I_a of eq (21) generic over the scalar.
//! - [`Controller`]: one object with parameters, state and preallocated workspaces; its
//!   [`Controller::step`] allocates nothing.
//! - [`SafetyParams`]: the box on τ_O, the joint-limit guard ([`LimitGuardParams`], a braking
//!   envelope on the torque, independent of the optimal term) and the divergence monitor
//!   ([`MonitorParams`]); each step's [`StepStatus`] says which of them acted.
//!
//! The seam every loop meets is in `step.rs`: a [`ControlInput`] (time, joint state, the slave's
//! [`TaskTarget`], obstacles) in, a [`StepReport`] out, through the [`SlaveController`] trait.
//! [`MasterTarget`] is one producer of targets: the paper's master mapped by eq (17); its
//! [`MasterReading`] is committed only after the controller accepted the step, so that a rejected
//! step leaves the velocity estimate unchanged.
//! [`analysis`] holds the closed-loop model's building blocks for tests and studies.
//!
//! Inside, imports run one way: `closed_loop.rs` drives `derivative_passes.rs` (the dual-number
//! passes), `planar/` (the pass along S for planar chains of three joints) and `stiff_part.rs`,
//! which all build on `control_law.rs` (τ_c and the types they share).

mod closed_loop;
mod control_law;
mod controller;
mod derivative_passes;
mod guard;
mod linalg;
mod master_map;
mod monitor;
mod null_space;
pub mod objective;
mod obstacle;
mod params;
mod pid_only;
mod planar;
mod potential_field;
mod safety;
mod sensitivity;
mod task_pid;

mod step;
mod stiff_part;
mod target;

/// The closed-loop model's building blocks, for tests and studies: the closed loop f(ξ, τ_O), its
/// linearization, the sensitivity integrator. Their methods take the closed loop's
/// [`analysis::OperatingPoint`] (target, q, q̇, q_I, τ_O); the stages of [`ClosedLoop`] take the
/// token of the stage before them ([`analysis::AtKinematics`], [`analysis::AtTorque`],
/// [`analysis::AtDynamics`]).
pub mod analysis {
    pub use super::closed_loop::{AtDynamics, AtKinematics, AtTorque, ClosedLoop};
    pub use super::control_law::{Linearization, OperatingPoint, SensitivityRates};
    pub use super::guard::diagonal_inertia_bound;
    pub use super::sensitivity::{SensitivityIntegrator, StiffPart};
}

pub(crate) use closed_loop::ClosedLoop;
pub(crate) use control_law::DERIVATIVE_CHUNK;
pub use control_law::SENSITIVITY_CHUNK;
pub use controller::{Controller, ControllerState};
pub use guard::{brake_torques, GuardAction, LimitGuard, LimitGuardParams};
pub use master_map::{MasterMap, VelocityEstimator};
pub use monitor::{DivergenceMonitor, MonitorParams, ResetReason, StepStatus};
pub use null_space::NULL_SPACE_REGULARIZATION;
pub use obstacle::{
    closest_point_on_segment, segment_distance, ObstacleObservation, MAX_OBSTACLES,
};
pub use params::{
    ControllerParams, ObstacleDistance, ParamError, SensitivityScheme, MAX_NULL_SPACE_DAMPING,
};
pub use pid_only::PidOnly;
pub use potential_field::{add_point_force, PotentialField, PotentialFieldParams};
pub use safety::{SafetyParams, TAU_O_SHARE_OF_EFFORT};
pub(crate) use sensitivity::SensitivityIntegrator;
pub use step::{
    ControlInput, SlaveController, StepError, StepReport, TaskTarget, MAX_STEP_PERIODS,
};
pub use target::{MasterReading, MasterTarget};
pub use task_pid::{TaskPid, TaskPidMethod, Tracking};
