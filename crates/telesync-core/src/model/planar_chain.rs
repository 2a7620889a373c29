//! Which chains move in a plane, and their in-plane geometry.
//!
//! A serial chain is planar when every joint is revolute about ±e_z of its own frame and every
//! joint frame's origin rotation R_PJ is a rotation about z. Then every joint axis is parallel
//! to the base's z axis, every body turns about z only (ω_i = ω_i e_z) and every point of a body
//! moves in a plane z = const. Its dynamics are those of the planar spatial algebra
//! (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, § 2.16), three numbers where the
//! general chain needs six (see [`crate::dynamics::planar_chain`]).
//!
//! What the joint torques of such a chain do not depend on, and why: τ_i is the z component of
//! the moment the outboard bodies need about joint i's axis. Body k's centre of mass moves in a
//! plane, so its acceleration is in-plane; its angular momentum about its centre of mass is
//! I_c ω e_z = ω (I_xz, I_yz, I_zz), whose rate is ω̇ I_c e_z + ω e_z × I_c e_z, and the z
//! component of e_z × (anything) is zero. So the z moments see only the mass m, the in-plane
//! centre of mass (c_x, c_y), I_zz and the in-plane components of gravity and of the joint
//! offsets: the out-of-plane offsets, c_z, the products I_xz, I_yz (and I_xx, I_yy, I_xy) and
//! gravity's z component change only the forces along z and the moments about x and y, which
//! the bearings carry. The same holds for M(q): the kinetic energy ½ Σ (m |v_c|² + I_zz ω²) has
//! only in-plane velocities.

use nalgebra::{Matrix3, Vector3};

use super::{Joint, JointKind};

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
