//! Serial chains from URDF.
//!
//! [`Urdf::read_file`] / [`Urdf::parse`] read the whole tree; [`Urdf::chain`] takes the chain
//! from a base link to a tool link (links off that path are ignored), folds fixed joints into
//! the bodies and frames around them, and builds a [`telesync_core::RobotModel`];
//! [`load_file`] / [`load_str`] do both and also refuse a chain without forward dynamics.
//!
//! Used: joints' `type`, `<origin xyz rpy>` (rpy as fixed x-y-z axes), `<parent>`, `<child>`,
//! `<axis>` (default x), `<limit lower upper effort velocity>` (effort or velocity 0 or absent:
//! no limit; lower or upper absent: 0, with a warning; continuous joints keep only effort and
//! velocity), `<dynamics damping>` (viscous friction); links' `<inertial>` (mass 0 or none: a
//! frame; mass > 0 with an all-zero tensor: a point mass); Drake's `<transmission>`
//! (`drake:rotor_inertia` × `drake:gear_ratio`², added to the mass matrix's diagonal). Ignored,
//! and listed in [`Urdf::ignored`]: `<visual>`, `<collision>`, `<material>`, `<gazebo>`,
//! sensors, other transmissions, `<calibration>`, `<safety_controller>`; `<dynamics friction>`
//! (Coulomb) and a tensor on a massless link are dropped with a warning.
//!
//! Refused, naming the file, the line and the element: more than [`MAX_BYTES`] of text or
//! [`MAX_DEPTH`] levels of nesting; a number not finite or out of range; duplicate link or joint
//! names (both lines); links that do not form a tree; on the chain taken, a negative mass, a
//! tensor about the centre of mass not positive semi-definite or breaking the triangle
//! inequality (within [`telesync_core::Inertial::TOLERANCE`]), mimic, floating and planar
//! joints, and more than [`telesync_core::RobotModel::MAX_DOF`] moving joints. A chain in which
//! some joint moves no inertia has kinematics and a mass matrix but no forward dynamics:
//! [`Urdf::chain`] builds it, [`Loaded::check_dynamics`] and [`load_file`] refuse it naming the
//! joint.

mod description;
mod error;
mod loader;
mod parse;
mod source;
mod transmission;
mod tree;

pub use description::{Ignored, JointType, Limit, Link, LinkInertial, Urdf, UrdfJoint};
pub use error::{UrdfError, Warning};
pub use loader::{load_file, load_str, LoadOptions, Loaded};
pub use source::{MAX_BYTES, MAX_DEPTH};
