//! Kinetic and potential energy of a chain, for the energy checks of [`crate::verify`].

use crate::kinematics::{dot, lift_vec};
use crate::{Real, RobotData, RobotModel};

/// Kinetic energy ½ vᵀ M v (J, rotor inertia included), from `data.mass_matrix`.
pub fn kinetic_energy_from_mass_matrix<T: Real>(data: &RobotData<T>, v: &[T]) -> T {
    let n = data.dof();
    let mut e = T::zero();
    for i in 0..n {
        for j in 0..n {
            e += v[i] * data.mass_matrix[(i, j)] * v[j];
        }
    }
    e * 0.5
}

/// Potential energy −Σ mᵢ gᵀ cᵢ (J, zero with every centre of mass at the base origin), at the
/// last kinematics.
pub fn potential_energy_at_kinematics<T: Real>(model: &RobotModel, data: &RobotData<T>) -> T {
    let g = lift_vec::<T>(&model.gravity);
    let mut e = T::zero();
    for (i, joint) in model.joints.iter().enumerate() {
        e -= dot(&g, &data.com[i]) * joint.body.mass;
    }
    e
}
