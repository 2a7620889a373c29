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

mod closed_loop;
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
mod potential_field;
mod sensitivity;
mod task_pid;

mod step;
mod stiff_part;
mod target;

/// The closed-loop model's building blocks, for tests and studies: the closed loop f(ξ, τ_O), its
/// linearization, the sensitivity integrator. Their methods take the closed loop's
/// [`analysis::OperatingPoint`] (target, q, q̇, q_I, τ_O). The `*_at_kinematics` and `*_at_torque`
/// methods of [`ClosedLoop`] read the kinematics and torque of the last call before
/// them: call them in the order their docs give, or use [`Controller`].
pub mod analysis {
    pub use super::closed_loop::{ClosedLoop, Linearization, OperatingPoint, SensitivityRates};
    pub use super::guard::diagonal_inertia_bound;
    pub use super::sensitivity::{SensitivityIntegrator, StiffPart};
}

pub use closed_loop::SENSITIVITY_CHUNK;
pub(crate) use closed_loop::{ClosedLoop, DERIVATIVE_CHUNK};
pub use controller::{Controller, ControllerState, MAX_OBSTACLES, MAX_STEP_PERIODS};
pub use guard::{brake_torques, GuardAction, LimitGuard, LimitGuardParams};
pub use master_map::{MasterMap, VelocityEstimator};
pub use monitor::{DivergenceMonitor, MonitorParams, ResetReason, StepStatus};
pub use null_space::NULL_SPACE_REGULARIZATION;
pub use obstacle::{closest_point_on_segment, segment_distance, ObstacleObservation};
pub use params::{
    ControllerParams, ObstacleDistance, ParamError, SafetyParams, SensitivityScheme,
    MAX_NULL_SPACE_DAMPING, TAU_O_SHARE_OF_EFFORT,
};
pub use pid_only::PidOnly;
pub use potential_field::{add_point_force, PotentialField, PotentialFieldParams};
pub(crate) use sensitivity::SensitivityIntegrator;
pub use step::{ControlInput, SlaveController, StepError, StepReport, TaskTarget};
pub use target::{MasterReading, MasterTarget};
pub use task_pid::{TaskPid, TaskPidMethod, Tracking};
