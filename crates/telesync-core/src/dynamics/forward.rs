//! Forward dynamics q̈ = M⁻¹ (τ − C q̇ − B q̇ − G): the mass matrix by the composite-rigid-body
//! algorithm, the bias by Newton–Euler at zero acceleration, and a Cholesky solve.

use super::mass_matrix::mass_matrix_at_kinematics;
use super::newton_euler::{rnea_from_kinematics, MAX_STACK_DOF};
use super::planar_chain;
use crate::kinematics::forward_kinematics;
use crate::{cholesky, ModelError, Real, RobotData, RobotModel};

/// Forward dynamics q̈ = M⁻¹ (τ − C v − B v − G) into `data.qdd`, through a Cholesky solve.
///
/// Also leaves M in `data.mass_matrix`, its factor in `data.mass_cholesky` and the bias
/// C v + B v + G in `data.tau`.
pub fn forward_dynamics<T: Real>(
    model: &RobotModel,
    data: &mut RobotData<T>,
    q: &[T],
    v: &[T],
    tau: &[T],
) -> Result<(), ModelError> {
    forward_kinematics(model, data, q);
    forward_dynamics_at_kinematics(model, data, q, v, tau)
}

/// [`forward_dynamics`] with `data`'s kinematics already at `q` (its rotations, points and the
/// joints' sines and cosines, as [`forward_kinematics`] leaves them; a planar chain reads only
/// the sines and cosines).
pub fn forward_dynamics_at_kinematics<T: Real>(
    model: &RobotModel,
    data: &mut RobotData<T>,
    q: &[T],
    v: &[T],
    tau: &[T],
) -> Result<(), ModelError> {
    mass_matrix_at_kinematics(model, data);
    let n = model.dof();
    if let Some(chain) = model.planar_chain() {
        planar_chain::inverse_dynamics(model, chain, data, v, None, true);
    } else {
        assert!(
            n <= MAX_STACK_DOF,
            "chains of more than {MAX_STACK_DOF} joints are not supported"
        );
        let zeros = [T::zero(); MAX_STACK_DOF];
        rnea_from_kinematics(model, data, q, v, &zeros[..n], true);
    }
    for i in 0..n {
        data.qdd[i] = tau[i] - data.tau[i];
    }
    cholesky::factor(&data.mass_matrix, &mut data.mass_cholesky)?;
    cholesky::solve_in_place(&data.mass_cholesky, &mut data.qdd);
    Ok(())
}
