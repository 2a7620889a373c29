//! telesync's numerical core.
//!
//! Robot models ([`RobotModel`]) are immutable descriptions of serial chains; every algorithm
//! writes into a preallocated [`RobotData<T>`] and is generic over the scalar `T` ([`Real`]),
//! so that `f64` and forward-mode dual numbers ([`scalar::Dual<N>`]) run the same code.
//! The [`control`] module holds the paper's synchronization controller: the Cartesian PID mapped
//! through Jᵀ plus the on-line gradient-flow optimal term with its sensitivities.
//!
//! Conventions: SI units throughout (m, rad, kg, N·m, s); world frame W is the chain's base link;
//! `q` joint positions (n), `v` joint velocities (n), `tau` joint efforts (n).
//! This crate does no I/O; URDF loading lives in `telesync-urdf`.
//!
//! # Putting the controller in your own loop
//!
//! Six names make the embedder's API: a [`RobotModel`] (here the paper's slave; a URDF arm
//! through `telesync_urdf::load_file`), [`ControllerParams`](control::ControllerParams), the
//! [`Controller`](control::Controller), the [`ControlInput`](control::ControlInput) it reads each
//! period with the slave's [`TaskTarget`](control::TaskTarget) and the
//! [`ObstacleObservation`](control::ObstacleObservation)s, and the
//! [`StepReport`](control::StepReport) it returns. Every method of comparison implements the
//! same [`SlaveController`](control::SlaveController) step.
//!
//! ```
//! use nalgebra::Vector3;
//! use telesync_core::control::{
//!     ControlInput, Controller, ControllerParams, ObstacleObservation, TaskTarget,
//! };
//! use telesync_core::robots::paper_slave;
//!
//! let slave = paper_slave();
//! let params = ControllerParams::paper(slave.dof());
//! let mut controller = Controller::new(slave, params).expect("the paper's parameters fit");
//! let obstacle = ObstacleObservation {
//!     position: Vector3::new(0.03, -0.28, 0.0), // m, in the slave's base frame
//!     radius: 0.02,                             // m
//!     stamp: 0.0,                               // s, when the camera saw it
//! };
//! let (q, v) = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]); // from the encoders
//! for tick in 0..5 {
//!     let report = controller
//!         .step(&ControlInput {
//!             time: tick as f64 * 0.002,
//!             q: &q,
//!             v: &v,
//!             target: TaskTarget::still([0.245, -0.2875, 0.0]),
//!             obstacles: &[obstacle],
//!         })
//!         .expect("finite readings");
//!     // Send report.tau (N·m, finite, within the effort limits) to the motors.
//!     assert!(report.tau.iter().all(|t| t.is_finite() && t.abs() <= 10.0));
//! }
//! ```

pub mod cholesky;
pub mod control;
pub mod dynamics;
pub mod error;
pub mod integrate;
pub mod kinematics;
mod lanes;
pub mod master;
pub mod model;
pub mod rng;
pub mod robots;
pub mod scalar;
pub mod sensing;
mod size;
pub mod verify;

pub use error::ModelError;
pub use kinematics::Kinematics;
pub use master::PantographMaster;
pub use model::{Inertial, Joint, JointKind, JointLimits, RobotData, RobotModel};
pub use scalar::Real;
