//! Serial chains from URDF.
//!
//! [`Urdf::read_file`] / [`Urdf::parse`] read the whole tree; [`Urdf::chain`] takes the chain
//! from a base link to a tool link (links off that path are ignored), folds fixed joints into
//! the bodies and frames around them, and builds a [`telesync_core::RobotModel`];
//! [`load_file`] / [`load_str`] do both and also refuse a chain without forward dynamics.
//!
//! The XML is read with `roxmltree` and the URDF elements by hand, not with `urdf-rs`: urdf-rs
//! reports no line numbers, refuses elements that do not change the dynamics (a `<texture/>`
//! without a file), and its recursive deserializer overflows the stack on deeply nested text.
//!
//! # What is accepted and what is refused
//! - Bounds first: at most [`MAX_BYTES`] of text and [`MAX_DEPTH`] levels of nesting.
//! - Every number read must be finite and in range; an error names the file, the line, the
//!   element and what was expected. Duplicate link or joint names are refused with both lines;
//!   the links must form a tree.
//! - A link with mass 0, or without `<inertial>`, is a frame (a non-zero tensor with mass 0 is
//!   dropped with a warning: rotational inertia needs mass). A mass > 0 with an all-zero
//!   tensor is a point mass. Otherwise the tensor about the centre of mass must be positive
//!   semi-definite and its principal moments obey the triangle inequality (within
//!   [`telesync_core::Inertial::TOLERANCE`]); a negative mass is refused. These physical
//!   checks apply to the links of the chain taken, so a bad finger does not stop the arm.
//! - A chain in which some joint moves no inertia (every body after it massless or on its
//!   axis, and no rotor inertia) has kinematics and a mass matrix but no forward dynamics:
//!   [`Urdf::chain`] builds it, [`Loaded::check_dynamics`] and [`load_file`] refuse it naming
//!   the joint.
//! - Mimic joints on the chain are refused naming the joint (telesync's joints are
//!   independent); off the chain they do not matter. Floating and planar joints on the chain
//!   are refused.
//! - More than [`telesync_core::RobotModel::MAX_DOF`] moving joints on a chain are refused.
//!
//! # What is used and what is ignored
//! - `<joint>`: `type`, `<origin xyz rpy>` (rpy as fixed x-y-z axes), `<parent>`, `<child>`,
//!   `<axis>` (default x), `<limit lower upper effort velocity>` (effort or velocity 0 or
//!   absent: no limit; lower or upper absent: 0, with a warning; no `<limit>`: unlimited).
//!   Continuous joints have no position limits but keep their effort and velocity limits.
//!   `<dynamics damping>` is the viscous friction; `<dynamics friction>` (Coulomb) is not
//!   modelled (a warning when non-zero). `<calibration>` and `<safety_controller>` are
//!   ignored (telesync has no homing and keeps to `<limit>`).
//! - `<transmission>` in Drake's convention
//!   (`<actuator><drake:rotor_inertia value=…/><drake:gear_ratio value=…/>`) gives the
//!   reflected rotor inertia, rotor inertia × gear ratio², added to the mass matrix's diagonal;
//!   other transmissions are ignored.
//! - `<visual>`, `<collision>`, `<material>` (and its `<texture>`, with or without a file),
//!   `<gazebo>`, sensors and any other element are ignored, and listed in [`Urdf::ignored`].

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
