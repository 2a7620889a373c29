//! Which chains move in a plane, and their in-plane geometry.
//!
//! A serial chain is planar when every joint is revolute about ±e_z of its own frame and every
//! joint frame's origin rotation R_PJ is a rotation about z: every joint axis is then parallel
//! to the base's z axis. Its dynamics run in planar spatial algebra
//! ([`crate::dynamics::planar_chain`], whose documentation says why the out-of-plane parts of
//! the geometry, the inertias and gravity move no joint), and its kinematics in plane geometry
//! ([`crate::kinematics::planar`]: every body turns about z by the sum of the joint angles).
//! Kept per joint: the origin's in-plane offset, its angle about z and the axis sign; the
//! bodies, friction and rotor inertia, and for the kinematics the origin's offset along z, are
//! read from the joints at each call.

use nalgebra::{Matrix3, Vector3};

use super::{Joint, JointKind};
use crate::Real;

/// Tolerance on the entries that make a rotation one about z (R_zz = 1, the other z entries 0)
/// and an axis ±e_z. Rotations from URDF angles about z only are exact to it.
pub(crate) const PLANAR_TOLERANCE: f64 = 1e-12;

/// One joint of a planar chain, in the plane of its parent frame P.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PlanarJoint {
    /// In-plane offset (x, y) of the joint frame's origin in P (m).
    pub(crate) offset: [f64; 2],
    /// (cos θ₀, sin θ₀) of the joint frame's origin rotation about z.
    pub(crate) origin_cos_sin: (f64, f64),
    /// Whether θ₀ ≠ 0 (the kernel then composes the angle θ₀ + σ q).
    pub(crate) origin_turned: bool,
    /// σ = ±1: the joint axis is σ e_z.
    pub(crate) sign: f64,
}

impl PlanarJoint {
    /// The joint's in-plane geometry, or `None` if it is not a revolute joint about ±e_z with an
    /// origin rotation about z.
    pub(crate) fn of(joint: &Joint) -> Option<Self> {
        if !matches!(joint.kind, JointKind::Revolute { .. }) {
            return None;
        }
        let a = joint.axis.into_inner();
        if !(a.x.abs() <= PLANAR_TOLERANCE && a.y.abs() <= PLANAR_TOLERANCE) {
            return None;
        }
        let r = &joint.origin_rotation;
        if !is_rotation_about_z(r) {
            return None;
        }
        let t: Vector3<f64> = joint.origin_translation;
        Some(Self {
            offset: [t.x, t.y],
            origin_cos_sin: (r[(0, 0)], r[(1, 0)]),
            origin_turned: !joint.origin_is_identity,
            sign: a.z.signum(),
        })
    }

    /// (cos, sin) of the angle θ₀ + σ q by which the joint turns its body from its parent, from
    /// cos q and σ sin q (the sign already applied, as each caller does it its own way): the
    /// angle sum with the origin's θ₀ where the origin is turned.
    #[inline(always)]
    pub(crate) fn joint_turn<T: Real>(&self, cos_q: T, signed_sin_q: T) -> (T, T) {
        if self.origin_turned {
            let (c0, s0) = self.origin_cos_sin;
            (
                cos_q * c0 - signed_sin_q * s0,
                cos_q * s0 + signed_sin_q * c0,
            )
        } else {
            (cos_q, signed_sin_q)
        }
    }
}

/// Whether R is a rotation about z: R_zz = 1 and R_xz, R_yz, R_zx, R_zy = 0, to
/// [`PLANAR_TOLERANCE`].
fn is_rotation_about_z(r: &Matrix3<f64>) -> bool {
    let small = |x: f64| x.abs() <= PLANAR_TOLERANCE;
    (r[(2, 2)] - 1.0).abs() <= PLANAR_TOLERANCE
        && small(r[(0, 2)])
        && small(r[(1, 2)])
        && small(r[(2, 0)])
        && small(r[(2, 1)])
}

/// The in-plane geometry of every joint of a planar chain (n).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct PlanarChain {
    pub(crate) joints: Vec<PlanarJoint>,
}

impl PlanarChain {
    /// The chain's planar geometry, or `None` if some joint is not planar (see the module
    /// documentation).
    pub(crate) fn detect(joints: &[Joint]) -> Option<Self> {
        let joints = joints
            .iter()
            .map(PlanarJoint::of)
            .collect::<Option<Vec<_>>>()?;
        Some(Self { joints })
    }
}
