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
    solve_at_mass_matrix_and_bias(data, tau)
}

/// q̈ = M⁻¹ (τ − N) into `data.qdd` from M and N in `data.mass_matrix` and `data.tau`, its
/// factor into `data.mass_cholesky`.
#[inline(always)]
fn solve_at_mass_matrix_and_bias<T: Real>(
    data: &mut RobotData<T>,
    tau: &[T],
) -> Result<(), ModelError> {
    for i in 0..data.qdd.len() {
        data.qdd[i] = tau[i] - data.tau[i];
    }
    cholesky::factor(&data.mass_matrix, &mut data.mass_cholesky)?;
    cholesky::solve_in_place(&data.mass_cholesky, &mut data.qdd);
    Ok(())
}

/// The mass matrix and bias of one model, made for it once (what
/// [`forward_dynamics_at_kinematics`] forms first), and the solve after them, in f64.
pub(crate) trait MassMatrixAndBias: std::fmt::Debug + Send + Sync {
    /// [`forward_dynamics_at_kinematics`] at the joints' sines and cosines in `data.sin_cos`
    /// (the kernel's model's `data`): M into `data.mass_matrix`, N = C v + B v + G into
    /// `data.tau`, M's factor into `data.mass_cholesky` and q̈ = M⁻¹ (τ − N) into `data.qdd`.
    fn forward_dynamics(
        &self,
        data: &mut RobotData<f64>,
        v: &[f64],
        tau: &[f64],
    ) -> Result<(), ModelError>;
}

impl<const N: usize> MassMatrixAndBias for planar_chain::PlanarMassMatrixAndBias<N> {
    /// [`solve_at_mass_matrix_and_bias`]'s operations with the factor and solve at the size N
    /// known when compiled.
    fn forward_dynamics(
        &self,
        data: &mut RobotData<f64>,
        v: &[f64],
        tau: &[f64],
    ) -> Result<(), ModelError> {
        let bias = self.mass_matrix_and_bias_of(data, v);
        data.tau.as_mut_slice()[..N].copy_from_slice(&bias);
        let tau: &[f64; N] = tau[..N].try_into().expect("N joints");
        let qdd: &mut [f64; N] = (&mut data.qdd.as_mut_slice()[..N])
            .try_into()
            .expect("N joints");
        for i in 0..N {
            qdd[i] = tau[i] - bias[i];
        }
        let (m, l) = (
            data.mass_matrix.as_slice(),
            data.mass_cholesky.as_mut_slice(),
        );
        cholesky::factor_slices(crate::size::Const::<N>, m, l)?;
        cholesky::solve_slice(crate::size::Const::<N>, data.mass_cholesky.as_slice(), qdd);
        Ok(())
    }
}

impl<const N: usize> planar_chain::PlanarMassMatrixAndBias<N> {
    /// M into `data.mass_matrix`; returns N = C v + B v + G.
    #[inline(always)]
    fn mass_matrix_and_bias_of(&self, data: &mut RobotData<f64>, v: &[f64]) -> [f64; N] {
        let sin_cos: &[(f64, f64); N] = data.sin_cos[..N].try_into().expect("N joints");
        let v: &[f64; N] = v[..N].try_into().expect("N joints");
        let mut bias = [0.0; N];
        self.mass_matrix_and_bias(sin_cos, v, data.mass_matrix.as_mut_slice(), &mut bias);
        bias
    }
}

/// The fixed-size kernel ([`planar_chain::PlanarMassMatrixAndBias`]) of a planar chain of up to
/// [`cholesky::FIXED_MAX`] joints, `None` for other models (which keep the general recursions).
pub(crate) fn fixed_size_mass_matrix_and_bias(
    model: &RobotModel,
) -> Option<std::sync::Arc<dyn MassMatrixAndBias>> {
    use planar_chain::PlanarMassMatrixAndBias as Kernel;
    use std::sync::Arc;
    fn made<const N: usize>(model: &RobotModel) -> Option<Arc<dyn MassMatrixAndBias>> {
        Kernel::<N>::of(model).map(|k| Arc::new(k) as Arc<dyn MassMatrixAndBias>)
    }
    match model.dof() {
        1 => made::<1>(model),
        2 => made::<2>(model),
        3 => made::<3>(model),
        4 => made::<4>(model),
        5 => made::<5>(model),
        6 => made::<6>(model),
        7 => made::<7>(model),
        _ => None,
    }
}

/// [`forward_dynamics_at_kinematics`] with M and N formed by `kernel`, made for `data`'s model.
pub(crate) fn forward_dynamics_at_kinematics_with(
    kernel: &dyn MassMatrixAndBias,
    data: &mut RobotData<f64>,
    v: &[f64],
    tau: &[f64],
) -> Result<(), ModelError> {
    kernel.forward_dynamics(data, v, tau)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robots::paper_slave;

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

    /// The fixed-size kernel, behind [`fixed_size_mass_matrix_and_bias`], gives the general
    /// kernel's M, factor, N and q̈, bit for bit, on chains of 1 to 7 joints (with friction,
    /// rotor inertia and centres of mass off the link's line) at states across the circle, at
    /// rest and fast (`tests/planar_fixed_size.rs` checks random chains).
    #[test]
    fn the_fixed_size_mass_matrix_and_bias_are_the_general_kernels_bit_for_bit() {
        use crate::robots::uniform_chain;
        let mut models = vec![paper_slave()];
        models.extend((1..=7).map(uniform_chain));
        models.extend((1..=7).map(|n| {
            let mut model = uniform_chain(n);
            for (i, joint) in model.joints.iter_mut().enumerate() {
                joint.damping = 0.3 + 0.1 * i as f64;
                joint.armature = 0.02 * (i + 1) as f64;
                joint.body.com.y = 0.05 * (i as f64 - 1.0);
                joint.body.inertia[(2, 2)] += 0.01 * i as f64;
            }
            model
        }));
        let mut checked = 0;
        for model in &models {
            let n = model.dof();
            let kernel = fixed_size_mass_matrix_and_bias(model).expect("a planar chain of ≤ 7");
            for k in 0..50 {
                let phase = 0.37 * k as f64;
                let q: Vec<f64> = (0..n)
                    .map(|i| 3.0 * (phase + 1.3 * i as f64).sin())
                    .collect();
                let speed = [0.0, 0.5, 8.0][k % 3];
                let v: Vec<f64> = (0..n).map(|i| speed * (phase - i as f64).cos()).collect();
                let tau: Vec<f64> = (0..n)
                    .map(|i| 2.0 * (0.5 * phase + i as f64).cos())
                    .collect();
                let mut general = RobotData::<f64>::new(model);
                forward_kinematics(model, &mut general, &q);
                let mut fixed = general.clone();
                forward_dynamics_at_kinematics(model, &mut general, &q, &v, &tau).unwrap();
                forward_dynamics_at_kinematics_with(kernel.as_ref(), &mut fixed, &v, &tau).unwrap();
                assert_eq!(general.mass_matrix, fixed.mass_matrix, "n = {n}, q = {q:?}");
                assert_eq!(general.tau, fixed.tau, "n = {n}, q = {q:?}, v = {v:?}");
                assert_eq!(general.mass_cholesky, fixed.mass_cholesky, "n = {n}");
                assert_eq!(general.qdd, fixed.qdd, "n = {n}");
                checked += 1;
            }
        }
        assert_eq!(checked, 50 * models.len());
        // Not a planar chain, or longer than the fixed sizes: no kernel.
        assert!(fixed_size_mass_matrix_and_bias(&paper_slave().without_planar_kernel()).is_none());
        assert!(fixed_size_mass_matrix_and_bias(&crate::robots::uniform_chain(8)).is_none());
    }
}

/// The forward dynamics run on telesync's dual numbers and on num-dual's give the same derivatives.
#[cfg(test)]
mod against_num_dual {
    use super::forward_dynamics;
    use crate::robots::spatial_chain;
    use crate::scalar::{seeded, Dual};
    use crate::{Real, RobotData};

    impl<const N: usize> Real for num_dual::DualSVec64<N> {
        #[inline(always)]
        fn cst(x: f64) -> Self {
            Self::from(x)
        }
        #[inline(always)]
        fn value(&self) -> f64 {
            self.re
        }
        #[inline(always)]
        fn sin_cos(self) -> (Self, Self) {
            num_dual::DualNum::sin_cos(&self)
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            num_dual::DualNum::sqrt(&self)
        }
        #[inline(always)]
        fn recip(self) -> Self {
            num_dual::DualNum::recip(&self)
        }
    }

    #[test]
    fn num_dual_and_telesyncs_dual_give_the_same_forward_dynamics_derivatives() {
        let model = spatial_chain();
        let (q, v, tau) = (
            [0.4, 0.1, 0.05, -0.6],
            [-0.3, 0.5, 0.2, 0.4],
            [0.2, -1.0, 3.0, 0.1],
        );
        let seeds = [[1.0, 0.3], [-0.7, 1.0], [0.5, -0.4], [0.2, 0.8]];
        let ours: Vec<Dual<2>> = (0..4).map(|i| seeded(q[i], seeds[i])).collect();
        let theirs: Vec<num_dual::DualSVec64<2>> = (0..4)
            .map(|i| {
                num_dual::DualSVec64::<2>::new(
                    q[i],
                    num_dual::Derivative::some(nalgebra::SVector::<f64, 2>::from(seeds[i])),
                )
            })
            .collect();
        let lift_ours = |x: &[f64]| {
            x.iter()
                .map(|&x| Dual::<2>::constant(x))
                .collect::<Vec<_>>()
        };
        let lift_theirs = |x: &[f64]| {
            x.iter()
                .map(|&x| num_dual::DualSVec64::<2>::from(x))
                .collect::<Vec<_>>()
        };
        let mut a = RobotData::<Dual<2>>::new(&model);
        let mut b = RobotData::<num_dual::DualSVec64<2>>::new(&model);
        forward_dynamics(&model, &mut a, &ours, &lift_ours(&v), &lift_ours(&tau)).unwrap();
        forward_dynamics(
            &model,
            &mut b,
            &theirs,
            &lift_theirs(&v),
            &lift_theirs(&tau),
        )
        .unwrap();
        for i in 0..4 {
            let eps = b.qdd[i].eps.0.unwrap();
            assert!((a.qdd[i].re - b.qdd[i].re).abs() < 1e-12);
            for k in 0..2 {
                assert!(eps[k].abs() > 1e-3, "q̈{i} moves along direction {k}");
                assert!(
                    (a.qdd[i].eps[k] - eps[k]).abs() < 1e-10,
                    "q̈{i} direction {k}: {} vs {}",
                    a.qdd[i].eps[k],
                    eps[k]
                );
            }
        }
    }
}
