//! Whether forward dynamics is defined for a chain: M(q) must be positive definite.
//!
//! M(q) is positive semi-definite by construction (½ vᵀ M v is a kinetic energy). It is singular
//! where some joint velocity moves no mass: a joint i whose bodies i..n are massless (or lie on
//! its axis) and that has no rotor inertia has M_ii = 0, and then the whole row i is zero. Such a
//! chain still has kinematics and a mass matrix, but no acceleration.

use crate::dynamics::mass_matrix;
use crate::rng::SplitMix64;
use crate::{cholesky, JointKind, ModelError, RobotData, RobotModel};

/// Checks that forward dynamics is defined for `model`: M(q) positive definite.
///
/// M is evaluated at q = 0 and at three pseudo-random configurations within the limits (±π rad
/// or ±1 m where a joint has none); the chain is refused only when it is singular at all four,
/// so that a singularity at one special pose is not mistaken for a degenerate chain. A joint
/// whose M_ii is below 1e-12 of the largest diagonal at every sample moves no inertia
/// ([`ModelError::JointMovesNoInertia`]); a chain singular at all four otherwise fails naming the
/// joint of the first pivot its Cholesky factor failed on ([`ModelError::JointsMoveSameInertia`]).
pub fn check_dynamics(model: &RobotModel) -> Result<(), ModelError> {
    let n = model.dof();
    let mut data = RobotData::<f64>::new(model);
    let mut rng = SplitMix64::new(0x7e1e_5c0c);
    let mut no_inertia = vec![true; n];
    let mut singular_at = None;
    let mut always_singular = true;
    for sample in 0..4 {
        let q = if sample == 0 {
            vec![0.0; n]
        } else {
            configuration_within_limits(model, &mut rng)
        };
        mass_matrix(model, &mut data, &q);
        let m = &data.mass_matrix;
        let largest = (0..n).map(|i| m[(i, i)]).fold(0.0, f64::max);
        for (i, flag) in no_inertia.iter_mut().enumerate() {
            *flag &= !(m[(i, i)] > 1e-12 * largest);
        }
        match cholesky::factor(&data.mass_matrix, &mut data.mass_cholesky) {
            Ok(()) => always_singular = false,
            Err(ModelError::NotPositiveDefinite { index, .. }) => {
                singular_at.get_or_insert(index);
            }
            Err(e) => return Err(e),
        }
    }
    if let Some(i) = no_inertia.iter().position(|&flag| flag) {
        return Err(ModelError::JointMovesNoInertia {
            joint: model.joints[i].name.clone(),
        });
    }
    match singular_at {
        Some(index) if always_singular => Err(ModelError::JointsMoveSameInertia {
            joint: model.joints[index].name.clone(),
            index,
        }),
        _ => Ok(()),
    }
}

/// A uniform configuration within the joint limits, clipped to ±π rad (revolute) or ±1 m
/// (prismatic).
fn configuration_within_limits(model: &RobotModel, rng: &mut SplitMix64) -> Vec<f64> {
    model
        .joints
        .iter()
        .map(|j| {
            let span = match j.kind {
                JointKind::Revolute { .. } => std::f64::consts::PI,
                JointKind::Prismatic => 1.0,
            };
            let lo = j.limits.lower.max(-span);
            let hi = j.limits.upper.min(span).max(lo);
            rng.uniform(lo, hi)
        })
        .collect()
}
