//! One moving joint of a serial chain and the body it carries.

use nalgebra::{Isometry3, Matrix3, Unit, Vector3};

use super::Inertial;
use crate::ModelError;

/// How a joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis (rad); `continuous` joints have no position limits.
    Revolute { continuous: bool },
    /// Translation along the axis (m).
    Prismatic,
}

/// Joint limits (rad or m; N·m or N; rad/s or m/s). Infinite where absent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
    pub effort: f64,
    pub velocity: f64,
}

impl Default for JointLimits {
    fn default() -> Self {
        Self {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            effort: f64::INFINITY,
            velocity: f64::INFINITY,
        }
    }
}

/// A moving joint and the rigid body it carries (body frame B = joint frame after the motion).
#[derive(Debug, Clone)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Pose of the joint frame J (before the motion) in the parent body frame P, X_PJ.
    pub origin: Isometry3<f64>,
    /// Unit joint axis in J (and in B: the motion leaves it fixed).
    pub axis: Unit<Vector3<f64>>,
    /// Mass properties of the body, in B.
    pub body: Inertial,
    pub limits: JointLimits,
    /// Viscous friction (N·m·s/rad or N·s/m), the diagonal of B in eq (3).
    pub damping: f64,
    /// Reflected rotor inertia (kg·m² or kg), added to the mass matrix's diagonal.
    pub armature: f64,
    /// Rotation of B in P as `rot_const + cos q · rot_cos + sin q · rot_sin` (revolute), or the
    /// constant R_PJ (prismatic, in `rot_const`).
    pub(crate) rot_const: Matrix3<f64>,
    pub(crate) rot_cos: Matrix3<f64>,
    pub(crate) rot_sin: Matrix3<f64>,
    /// R_PJ and p_PJ of `origin`, for the body-frame recursions.
    pub(crate) origin_rotation: Matrix3<f64>,
    pub(crate) origin_translation: Vector3<f64>,
    /// Whether R_PJ is the identity (the recursions then skip it).
    pub(crate) origin_is_identity: bool,
}

impl Joint {
    /// A joint of the given kind; limits infinite, no friction, no rotor inertia.
    pub fn new(
        name: impl Into<String>,
        kind: JointKind,
        origin: Isometry3<f64>,
        axis: Vector3<f64>,
        body: Inertial,
    ) -> Result<Self, ModelError> {
        let name = name.into();
        let norm = axis.norm();
        if !(norm.is_finite() && norm > 1e-12) {
            return Err(ModelError::BadAxis {
                joint: name,
                axis: [axis.x, axis.y, axis.z],
            });
        }
        body.validate(&format!("the body of joint `{name}`"))?;
        let axis = Unit::new_normalize(axis);
        let r_pj = origin.rotation.to_rotation_matrix().into_inner();
        let aat = axis.into_inner() * axis.transpose();
        let (rot_const, rot_cos, rot_sin) = match kind {
            // Rodrigues: R(a, q) = a aᵀ + cos q (I − a aᵀ) + sin q [a]×.
            JointKind::Revolute { .. } => (
                r_pj * aat,
                r_pj * (Matrix3::identity() - aat),
                r_pj * axis.cross_matrix(),
            ),
            JointKind::Prismatic => (r_pj, Matrix3::zeros(), Matrix3::zeros()),
        };
        Ok(Self {
            name,
            kind,
            origin,
            axis,
            body,
            limits: JointLimits::default(),
            damping: 0.0,
            armature: 0.0,
            rot_const,
            rot_cos,
            rot_sin,
            origin_rotation: r_pj,
            origin_translation: origin.translation.vector,
            origin_is_identity: r_pj == Matrix3::identity(),
        })
    }

    /// A revolute joint with position limits.
    pub fn revolute(
        name: impl Into<String>,
        origin: Isometry3<f64>,
        axis: Vector3<f64>,
        body: Inertial,
    ) -> Result<Self, ModelError> {
        Self::new(
            name,
            JointKind::Revolute { continuous: false },
            origin,
            axis,
            body,
        )
    }

    /// Sets the limits, checking that they are ordered and that effort and velocity are positive.
    pub fn with_limits(mut self, limits: JointLimits) -> Result<Self, ModelError> {
        let bad = |what, value, expected| ModelError::BadParameter {
            joint: self.name.clone(),
            what,
            value,
            expected,
        };
        if limits.lower.is_nan() || limits.upper.is_nan() || limits.lower > limits.upper {
            return Err(bad(
                "the lower limit",
                limits.lower,
                "a number not above the upper limit",
            ));
        }
        if !(limits.effort > 0.0) {
            return Err(bad("the effort limit", limits.effort, "a positive number"));
        }
        if !(limits.velocity > 0.0) {
            return Err(bad(
                "the velocity limit",
                limits.velocity,
                "a positive number",
            ));
        }
        self.limits = limits;
        Ok(self)
    }

    /// Sets the viscous friction coefficient (≥ 0).
    pub fn with_damping(mut self, damping: f64) -> Result<Self, ModelError> {
        if !(damping.is_finite() && damping >= 0.0) {
            return Err(ModelError::BadParameter {
                joint: self.name.clone(),
                what: "the damping",
                value: damping,
                expected: "a finite number ≥ 0",
            });
        }
        self.damping = damping;
        Ok(self)
    }

    /// Sets the reflected rotor inertia (≥ 0).
    pub fn with_armature(mut self, armature: f64) -> Result<Self, ModelError> {
        if !(armature.is_finite() && armature >= 0.0) {
            return Err(ModelError::BadParameter {
                joint: self.name.clone(),
                what: "the rotor inertia",
                value: armature,
                expected: "a finite number ≥ 0",
            });
        }
        self.armature = armature;
        Ok(self)
    }

    /// Whether the joint frame's origin rotation R_PJ is the identity (its frame only shifted
    /// from the parent's, as in planar chains).
    pub fn origin_rotation_is_identity(&self) -> bool {
        self.origin_is_identity
    }

    /// Whether the joint rotates.
    pub fn is_revolute(&self) -> bool {
        matches!(self.kind, JointKind::Revolute { .. })
    }
}
