//! The planar mass matrix and bias of [`super::mass_matrix_and_bias`] for a chain of N joints
//! known when compiled, in f64 on the stack: the controller's forward dynamics at the measured
//! state, once a tick.
//!
//! The recursions (composite-rigid-body for M, Newton–Euler at zero acceleration with gravity
//! for the bias C v + B v + G) and their floating-point operations are the general kernel's, in
//! the same order, so M and the bias are the same to the last bit (the tests check it). What
//! differs, as in [`super::PlanarArticulatedBody`]:
//! - the model's constants that every call reads (each body's rigid inertia m, h = m c,
//!   Î = I_zz + m |c|², which the general kernel forms twice a call; the joints' geometry,
//!   friction and rotor inertia; gravity) are gathered when the kernel is made;
//! - σ x is the product by σ = ±1 (exact: the same bits as the negation or x itself) rather
//!   than a branch;
//! - the transforms and forces live in fixed-size arrays rather than `RobotData`'s scratch
//!   (which the general kernel leaves behind and nothing reads), so that the loops unroll and
//!   carry no index checks.
//!
//! It reads the model's bodies, friction and rotor inertia when made: a model edited after
//! that needs a new kernel.

use super::constants::PlanarChainConstants;
use super::{Planar, PlanarTransform};
use crate::RobotModel;

/// The constants of the planar mass matrix and bias for a chain of N joints.
#[derive(Debug, Clone)]
pub struct PlanarMassMatrixAndBias<const N: usize> {
    /// The chain's constants.
    chain: PlanarChainConstants<N>,
}

impl<const N: usize> PlanarMassMatrixAndBias<N> {
    /// The kernel of `model`, or `None` unless it is a planar chain
    /// ([`RobotModel::is_planar`]) of N joints.
    pub fn of(model: &RobotModel) -> Option<Self> {
        Some(Self {
            chain: PlanarChainConstants::of(model)?,
        })
    }

    /// The mass matrix M(q) (N × N, column-major, rotor inertia on the diagonal) into
    /// `mass_matrix` and the bias C(q, v) v + B v + G(q) (N·m) into `bias`, at the joints'
    /// (sin q, cos q) as [`crate::kinematics::forward_kinematics`] leaves them in
    /// `data.sin_cos`, and the joint velocities v (rad/s).
    #[inline(always)]
    pub fn mass_matrix_and_bias(
        &self,
        sin_cos: &[(f64, f64); N],
        v: &[f64; N],
        mass_matrix: &mut [f64],
        bias: &mut [f64; N],
    ) {
        let transform: [PlanarTransform<f64>; N] =
            std::array::from_fn(|i| self.chain.transform(i, sin_cos[i]));
        self.mass_matrix_at(&transform, &mut mass_matrix[..N * N]);
        self.bias_at(&transform, v, bias);
    }

    /// [`super::mass_matrix`]'s composite-rigid-body recursion at the joints' transforms.
    #[inline(always)]
    fn mass_matrix_at(&self, transform: &[PlanarTransform<f64>; N], mass_matrix: &mut [f64]) {
        let mut composite = self.chain.bodies[N - 1];
        for j in (0..N).rev() {
            if j + 1 < N {
                let outboard = composite.in_parent(&transform[j + 1]);
                composite = self.chain.bodies[j].add(&outboard);
            }
            // F = I^c_j S_j / σ_j, carried inward; M_ij = σ_i σ_j F_n.
            let sign_j = self.chain.joints[j].sign;
            let mut f = Planar {
                z: composite.about_origin,
                x: -composite.hy,
                y: composite.hx,
            };
            mass_matrix[j + j * N] = f.z + self.chain.armature[j];
            for i in (0..j).rev() {
                f = transform[i + 1].force_to_parent(&f);
                let m_ij = (sign_j * self.chain.joints[i].sign) * f.z;
                mass_matrix[i + j * N] = m_ij;
                mass_matrix[j + i * N] = m_ij;
            }
        }
    }

    /// [`super::inverse_dynamics`] at zero acceleration with gravity, at the joints' transforms.
    #[inline(always)]
    fn bias_at(&self, transform: &[PlanarTransform<f64>; N], v: &[f64; N], bias: &mut [f64; N]) {
        let mut force = [Planar::zero(); N];
        let (mut vel_p, mut acc_p) = (Planar::zero(), self.chain.base);
        for i in 0..N {
            let x = &transform[i];
            let rate = self.chain.joints[i].sign * v[i];
            let mut vel = x.motion_to_child(&vel_p);
            let mut acc = x.motion_to_child(&acc_p);
            vel.z += rate;
            // v ×ₘ S q̇ = [0; v_y σ q̇; −v_x σ q̇].
            acc.x += vel.y * rate;
            acc.y -= vel.x * rate;
            let inertia = &self.chain.bodies[i];
            force[i] = inertia
                .apply(&acc)
                .add(vel.cross_force(&inertia.apply(&vel)));
            vel_p = vel;
            acc_p = acc;
        }
        for i in (0..N).rev() {
            let f = force[i];
            bias[i] = self.chain.joints[i].sign * f.z + v[i] * self.chain.damping[i];
            if i > 0 {
                let f_parent = transform[i].force_to_parent(&f);
                force[i - 1] = force[i - 1].add(f_parent);
            }
        }
    }
}
