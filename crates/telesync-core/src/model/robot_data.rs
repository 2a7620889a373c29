//! Preallocated buffers of the algorithms, one set per scalar type.
//!
//! [`RobotData<T>`] is built once from a [`RobotModel`] with every buffer the kinematics and the
//! dynamics write, each of a size fixed by the number of joints n; the algorithms take
//! `(&RobotModel, &mut RobotData<T>, …)`, say in which fields their results land, and allocate
//! nothing. Fields that an algorithm reads from an earlier one (the kinematics' rotations, axes
//! and (sin q, cos q) for the dynamics; M and its factor for the controller) hold the last call's
//! values until the next call overwrites them.
//!
//! The recursions that keep more than vectors and matrices per body define their per-body type
//! beside their algorithm and name it through [`BodyWorkspaces`], which every scalar implements:
//! the data holds n of each without this module knowing their contents.

use std::fmt::Debug;

use nalgebra::{DMatrix, DVector, Matrix3, Matrix3xX, Vector3};

use super::RobotModel;
use crate::Real;

/// The per-body workspace types of the recursions, for the scalar `Self`: each is defined beside
/// the algorithm that uses it, which implements this trait for every [`Real`].
pub(crate) trait BodyWorkspaces {
    /// The articulated-body algorithm's quantities of one body.
    type ArticulatedBody: Copy + Debug;
    /// The planar kernel's quantities of one body.
    type PlanarBody: Copy + Debug;
    /// An articulated body with every quantity zero.
    fn zero_articulated_body() -> Self::ArticulatedBody;
    /// A planar body with every quantity zero (and its transform the identity).
    fn zero_planar_body() -> Self::PlanarBody;
}

/// Everything the algorithms compute, allocated once from a model and reused across calls.
///
/// Frames: W world (base link), B_i body of joint i, E tool. Results land in the fields named in
/// each algorithm's documentation. n = number of joints.
#[derive(Debug, Clone)]
pub struct RobotData<T: Real> {
    /// Rotation R_WBi of each body (n × 3 × 3).
    pub rotation: Vec<Matrix3<T>>,
    /// Origin p_WBi of each body frame (n × 3, m): on the joint axis.
    pub position: Vec<Vector3<T>>,
    /// Joint axis z_i in W (n × 3, unit).
    pub axis: Vec<Vector3<T>>,
    /// Centre of mass p_WCi of each body (n × 3, m).
    pub com: Vec<Vector3<T>>,
    /// Start point of each link segment, the joint point before a prismatic slide (n × 3, m).
    pub link_start: Vec<Vector3<T>>,
    /// Far end of each link (n × 3, m): the next joint's point, the tool for the last link.
    pub link_end: Vec<Vector3<T>>,
    /// Tool rotation R_WE.
    pub tool_rotation: Matrix3<T>,
    /// Tool position p_WE (m).
    pub tool_position: Vector3<T>,
    /// Tool-position Jacobian ∂p_WE/∂q (3 × n).
    pub jacobian: Matrix3xX<T>,
    /// Joint-space mass matrix M(q), rotor inertia included (n × n, kg·m²).
    pub mass_matrix: DMatrix<T>,
    /// Lower Cholesky factor L of M = L Lᵀ (n × n; the strict upper part is unused).
    pub mass_cholesky: DMatrix<T>,
    /// Joint efforts of the last inverse-dynamics call (n, N·m or N).
    pub tau: DVector<T>,
    /// Joint accelerations of the last forward-dynamics call (n, rad/s² or m/s²).
    pub qdd: DVector<T>,
    // Recursion scratch (n each): angular velocity and acceleration, body-origin acceleration,
    // inertial force and moment of each body, and the composite bodies of the CRBA.
    pub(crate) omega: Vec<Vector3<T>>,
    pub(crate) omega_dot: Vec<Vector3<T>>,
    pub(crate) accel: Vec<Vector3<T>>,
    pub(crate) force: Vec<Vector3<T>>,
    pub(crate) moment: Vec<Vector3<T>>,
    pub(crate) composite_mass: Vec<T>,
    pub(crate) composite_com: Vec<Vector3<T>>,
    pub(crate) composite_inertia: Vec<Matrix3<T>>,
    /// The articulated-body algorithm's per-body quantities (n).
    pub(crate) articulated: Vec<<T as BodyWorkspaces>::ArticulatedBody>,
    /// The planar kernel's per-body quantities (n), for planar chains.
    pub(crate) planar: Vec<<T as BodyWorkspaces>::PlanarBody>,
    /// (sin q_i, cos q_i) of each revolute joint, (0, 1) for a prismatic one (n).
    pub sin_cos: Vec<(T, T)>,
}

impl<T: Real> RobotData<T> {
    /// Allocates every buffer the algorithms need for `model`.
    pub fn new(model: &RobotModel) -> Self {
        let n = model.dof();
        let z3 = Vector3::from_element(T::zero());
        let z33 = Matrix3::from_element(T::zero());
        Self {
            rotation: vec![z33; n],
            position: vec![z3; n],
            axis: vec![z3; n],
            com: vec![z3; n],
            link_start: vec![z3; n],
            link_end: vec![z3; n],
            tool_rotation: z33,
            tool_position: z3,
            jacobian: Matrix3xX::from_element(n, T::zero()),
            mass_matrix: DMatrix::from_element(n, n, T::zero()),
            mass_cholesky: DMatrix::from_element(n, n, T::zero()),
            tau: DVector::from_element(n, T::zero()),
            qdd: DVector::from_element(n, T::zero()),
            omega: vec![z3; n],
            omega_dot: vec![z3; n],
            accel: vec![z3; n],
            force: vec![z3; n],
            moment: vec![z3; n],
            composite_mass: vec![T::zero(); n],
            composite_com: vec![z3; n],
            composite_inertia: vec![z33; n],
            articulated: vec![<T as BodyWorkspaces>::zero_articulated_body(); n],
            planar: vec![<T as BodyWorkspaces>::zero_planar_body(); n],
            sin_cos: vec![(T::zero(), T::zero()); n],
        }
    }

    /// Number of joints the data was built for.
    pub fn dof(&self) -> usize {
        self.tau.len()
    }
}
