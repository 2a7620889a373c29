//! The immutable robot model and its preallocated data: the floor every algorithm stands on.
//!
//! - [`RobotModel`]: a serial chain from the base link (world frame W) to the tool frame E, its
//!   n moving [`Joint`]s, the tool offset X_BE and gravity g in W (m/s²). Built once, with
//!   1 ≤ n ≤ [`RobotModel::MAX_DOF`] and g finite; whether forward dynamics is defined for it
//!   is a separate check (`verify::check_dynamics`).
//! - [`Joint`]: its kind (revolute, rad; prismatic, m), origin X_PJ in its parent's frame, unit
//!   axis in its own frame, [`JointLimits`], viscous friction b (N·m·s/rad or N·s/m), rotor
//!   inertia J (kg·m² or kg), and the body it carries; each setter checks its numbers.
//! - [`Inertial`]: mass m (kg), centre of mass c in the body frame (m), inertia I_c about c
//!   (kg·m²); [`Inertial::validate`] checks m ≥ 0 and I_c symmetric positive semi-definite,
//!   obeying the triangle inequality.
//! - Planar chains (every joint about ±z, every origin turned about z only) are found when the
//!   model is built, with their in-plane geometry, for the planar kernels of the kinematics and
//!   the dynamics.
//! - [`RobotData<T>`]: every buffer the algorithms write, allocated once from the model.

mod inertial;
mod joint;
mod planar_chain;
mod robot_data;
mod robot_model;

pub use inertial::Inertial;
pub use joint::{Joint, JointKind, JointLimits};
pub(crate) use planar_chain::{PlanarChain, PlanarJoint};
pub(crate) use robot_data::BodyWorkspaces;
pub use robot_data::RobotData;
pub use robot_model::RobotModel;
