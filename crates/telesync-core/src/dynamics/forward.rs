//! Forward dynamics q̈ = M⁻¹ (τ − C q̇ − B q̇ − G): the mass matrix by the composite-rigid-body
//! algorithm, the bias by Newton–Euler at zero acceleration, and a Cholesky solve. For a planar
//! chain both recursions run on the joints' transforms formed once.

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
    let n = model.dof();
    if let Some(chain) = model.planar_chain() {
        planar_chain::mass_matrix_and_bias(model, chain, data, v);
    } else {
        mass_matrix_at_kinematics(model, data);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planar::paper_slave;

    /// The planar chain's M and bias formed together are those of the two recursions run apart.
    #[test]
    fn the_planar_mass_matrix_and_bias_together_are_those_of_the_recursions_apart() {
        let model = paper_slave();
        let chain = model.planar_chain().expect("the paper's slave is planar");
        let (q, v, tau) = ([0.4, -0.9, 1.0], [0.7, -0.3, 0.2], [0.5, -0.2, 0.1]);
        let mut together = RobotData::<f64>::new(&model);
        forward_kinematics(&model, &mut together, &q);
        let mut apart = together.clone();
        forward_dynamics_at_kinematics(&model, &mut together, &q, &v, &tau).unwrap();
        planar_chain::mass_matrix(&model, chain, &mut apart);
        planar_chain::inverse_dynamics(&model, chain, &mut apart, &v, None, true);
        assert!(apart.tau.amax() > 0.1 && apart.mass_matrix.amax() > 0.01);
        assert_eq!(together.mass_matrix, apart.mass_matrix);
        assert_eq!(together.tau, apart.tau);
    }
}
