//! The constants every fixed-size planar kernel reads, gathered once when a kernel is made:
//! the joints' in-plane geometry, each body's rigid inertia about its frame's origin (m,
//! h = m c, Î = I_zz + m |c|², which the run-time-size kernel forms at every call), the joints'
//! friction and rotor inertia, and gravity as the base's acceleration.
//!
//! They are the model's at the time: a model edited after that needs new kernels.

use super::{Planar, PlanarTransform, RigidInertia};
use crate::model::PlanarJoint;
use crate::RobotModel;

/// The constants of a planar chain of N joints (see the module documentation).
#[derive(Debug, Clone)]
pub(crate) struct PlanarChainConstants<const N: usize> {
    pub(crate) joints: [PlanarJoint; N],
    /// Each body's rigid inertia about its frame's origin.
    pub(crate) bodies: [RigidInertia<f64>; N],
    /// Rotor inertia J_i (kg·m²) and viscous friction b_i (N·m·s/rad) of each joint.
    pub(crate) armature: [f64; N],
    pub(crate) damping: [f64; N],
    /// The base's acceleration [0; −g_x; −g_y] (m/s²).
    pub(crate) base: Planar<f64>,
}

impl<const N: usize> PlanarChainConstants<N> {
    /// The constants of `model`, or `None` unless it is a planar chain
    /// ([`RobotModel::is_planar`]) of N ≥ 1 joints.
    pub(crate) fn of(model: &RobotModel) -> Option<Self> {
        let chain = model.planar_chain()?;
        if N == 0 || model.dof() != N || chain.joints.len() != N {
            return None;
        }
        Some(Self {
            joints: std::array::from_fn(|i| chain.joints[i]),
            bodies: std::array::from_fn(|i| RigidInertia::of(&model.joints[i].body)),
            armature: std::array::from_fn(|i| model.joints[i].armature),
            damping: std::array::from_fn(|i| model.joints[i].damping),
            base: super::base_acceleration(model, true),
        })
    }

    /// Joint i's transform at its (sin q, cos q): [`PlanarTransform::of`] with σ s a product
    /// (by σ = ±1: exact, the same bits as the branch).
    #[inline(always)]
    pub(crate) fn transform(&self, i: usize, (s, c): (f64, f64)) -> PlanarTransform<f64> {
        let joint = &self.joints[i];
        let (cos, sin) = joint.joint_turn(c, joint.sign * s);
        PlanarTransform {
            cos,
            sin,
            offset: joint.offset,
        }
    }
}
