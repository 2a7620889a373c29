//! The immutable robot model and its preallocated data.

mod inertial;
mod joint;
mod planar_chain;
mod robot_data;
mod robot_model;

pub use inertial::Inertial;
pub use joint::{Joint, JointKind, JointLimits};
pub(crate) use planar_chain::{PlanarChain, PlanarJoint};
pub use robot_data::RobotData;
pub use robot_model::RobotModel;
