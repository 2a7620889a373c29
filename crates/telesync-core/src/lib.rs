//! telesync's numerical core.
//!
//! Robot models ([`RobotModel`]) are immutable descriptions of serial chains; every algorithm
//! writes into a preallocated [`RobotData<T>`] and is generic over the scalar `T` ([`Real`]),
//! so that `f64` and forward-mode dual numbers (num-dual's `DualSVec64<N>`) run the same code.
//! The [`control`] module holds the paper's synchronization controller: the Cartesian PID mapped
//! through Jᵀ plus the on-line gradient-flow optimal term with its sensitivities.
//!
//! Conventions: SI units throughout (m, rad, kg, N·m, s); world frame W is the chain's base link;
//! `q` joint positions (n), `v` joint velocities (n), `tau` joint efforts (n).
//! This crate does no I/O; URDF loading lives in `telesync-urdf`.

pub mod cholesky;
pub mod control;
pub mod dynamics;
pub mod error;
pub mod kinematics;
pub mod master;
pub mod model;
pub mod planar;
pub mod scalar;
pub mod sensing;
pub mod verify;

pub use error::ModelError;
pub use kinematics::Kinematics;
pub use master::PantographMaster;
pub use model::{Inertial, Joint, JointKind, JointLimits, RobotData, RobotModel};
pub use scalar::Real;
