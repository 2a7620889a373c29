//! Rigid-body dynamics of a serial chain: M(q) q̈ + C(q, q̇) q̇ + B q̇ + G(q) = τ (eq 3).
//!
//! - [`newton_euler`]: inverse dynamics by the recursive Newton–Euler algorithm in body frames,
//!   and the bias and gravity torques it gives at zero acceleration.
//! - [`mass_matrix`](mod@mass_matrix): M(q) by the composite-rigid-body algorithm, in the world frame W.
//! - [`forward`]: q̈ = M⁻¹ (τ − C q̇ − B q̇ − G) through the Cholesky factor of M.
//! - [`articulated_body`]: the same q̈ by the articulated-body algorithm, in O(n) without M
//!   (the simulated plant's).
//! - [`energy`]: kinetic and potential energy.
//! - [`planar_chain`]: the same inverse dynamics, mass matrix and articulated-body forward
//!   dynamics in planar spatial algebra (3-vectors, 3 × 3 inertias), which the functions above
//!   run instead of their general (6-D) recursions when the chain is planar
//!   ([`crate::RobotModel::is_planar`]; [`crate::RobotModel::without_planar_kernel`] keeps the
//!   general ones).
//!
//! The rotor inertia (armature) of each joint adds to the diagonal of M; viscous friction B q̇ is
//! part of the bias. A second Newton–Euler recursion, in the world frame, checks the first one
//! (`verify::rnea_at_kinematics`, the oracle of the tests).

pub mod articulated_body;
pub mod energy;
pub mod forward;
pub mod mass_matrix;
pub mod newton_euler;
pub mod planar_chain;

pub use articulated_body::articulated_body_forward_dynamics;
pub use energy::{kinetic_energy_from_mass_matrix, potential_energy_at_kinematics};
pub use forward::{forward_dynamics, forward_dynamics_at_kinematics};
pub use mass_matrix::{mass_matrix, mass_matrix_at_kinematics};
pub use newton_euler::{
    bias_at_kinematics, forward_kinematics_and_gravity, gravity_at_kinematics, inverse_dynamics,
    rnea, rnea_from_kinematics,
};

/// The recursions' per-body workspaces, defined beside them, held n of each by
/// [`crate::RobotData`].
impl<T: crate::Real> crate::model::BodyWorkspaces for T {
    type ArticulatedBody = articulated_body::ArticulatedBody<T>;
    type PlanarBody = planar_chain::PlanarBody<T>;
    fn zero_articulated_body() -> Self::ArticulatedBody {
        articulated_body::ArticulatedBody::zero()
    }
    fn zero_planar_body() -> Self::PlanarBody {
        planar_chain::PlanarBody::zero()
    }
}
