//! The planar inverse dynamics at constant accelerations of
//! [`super::inverse_dynamics_at_constant_acceleration`] for a chain of N joints known when
//! compiled, on the stack: the dual-number pass along the sensitivities, once a tick.
//!
//! The recursion and its floating-point operations are the general kernel's, in the same
//! order, so τ and its derivative parts are the same to the last bit (the tests check it).
//! What differs, as in [`super::PlanarMassMatrixAndBias`]:
//! - the model's constants that every call reads (each body's rigid inertia m, h = m c,
//!   Î = I_zz + m |c|², which the general kernel forms at every call; the joints' geometry,
//!   friction and rotor inertia; gravity) are gathered when the kernel is made;
//! - σ x is the product by σ = ±1 (exact: the same bits as the negation or x itself) rather
//!   than a branch;
//! - the transforms and forces live in fixed-size arrays rather than `RobotData`'s scratch, so
//!   that the loops unroll and carry no index checks.
//!
//! It reads the model's bodies, friction and rotor inertia when made: a model edited after
//! that needs a new kernel.

use super::constants::PlanarChainConstants;
use super::{Planar, PlanarTransform};
use crate::{Real, RobotModel};

/// The constants of the planar inverse dynamics for a chain of N joints.
#[derive(Debug, Clone)]
pub(crate) struct PlanarInverseDynamics<const N: usize> {
    /// The chain's constants.
    chain: PlanarChainConstants<N>,
}

impl<const N: usize> PlanarInverseDynamics<N> {
    /// The kernel of `model`, or `None` unless it is a planar chain
    /// ([`RobotModel::is_planar`]) of N joints.
    pub(crate) fn of(model: &RobotModel) -> Option<Self> {
        Some(Self {
            chain: PlanarChainConstants::of(model)?,
        })
    }

    /// σ_i of each joint's axis σ_i e_z.
    pub(crate) fn signs(&self) -> [f64; N] {
        std::array::from_fn(|i| self.chain.joints[i].sign)
    }

    /// τ = ID(q, v, a) (N·m) into `tau`, gravity only if `with_gravity`, at the joints'
    /// (sin q, cos q) `sin_cos`, the joint velocities `v` (rad/s) and the accelerations `a`
    /// (rad/s²) held constant: [`super::inverse_dynamics_at_constant_acceleration`], whose
    /// documentation says what it leaves out. `force` is the bodies' scratch (each body's
    /// force, then with its outboard bodies').
    #[inline(always)]
    pub(crate) fn at_constant_acceleration<T: Real>(
        &self,
        sin_cos: &[(T, T); N],
        v: &[T; N],
        a: &[f64; N],
        with_gravity: bool,
        force: &mut [Planar<T>; N],
        tau: &mut [T; N],
    ) {
        let transform: [PlanarTransform<T>; N] =
            std::array::from_fn(|i| PlanarTransform::of(&self.chain.joints[i], sin_cos[i]));
        let base = if with_gravity {
            self.chain.base
        } else {
            Planar::zero()
        };
        let (mut vel_p, mut acc_p) = (Planar::<T>::zero(), Planar::<T>::zero());
        for i in 0..N {
            let x = &transform[i];
            let sign = self.chain.joints[i].sign;
            let rate = v[i] * sign;
            let inertia = &self.chain.bodies[i];
            if i == 0 {
                let [rx, ry] = x.offset;
                let (ax, ay) = x.turn_back_constant(base.x - base.z * ry, base.y + base.z * rx);
                let acc = Planar {
                    z: T::cst(base.z + sign * a[i]),
                    x: ax,
                    y: ay,
                };
                force[i] = Planar {
                    z: inertia.apply(&acc).z,
                    ..Planar::zero()
                };
                vel_p = Planar {
                    z: rate,
                    x: T::zero(),
                    y: T::zero(),
                };
                acc_p = acc;
            } else {
                let mut vel = x.motion_to_child(&vel_p);
                let mut acc = x.motion_to_child(&acc_p);
                vel.z += rate;
                // v ×ₘ S q̇ = [0; v_y σ q̇; −v_x σ q̇].
                acc.x += vel.y * rate;
                acc.y -= vel.x * rate;
                acc.z = acc.z + sign * a[i];
                let velocity_product = vel.cross_force(&inertia.apply(&vel));
                force[i] = inertia.apply(&acc).add(velocity_product);
                vel_p = vel;
                acc_p = acc;
            }
        }
        for i in (0..N).rev() {
            let f = force[i];
            tau[i] = f.z * self.chain.joints[i].sign
                + v[i] * self.chain.damping[i]
                + a[i] * self.chain.armature[i];
            if i > 1 {
                let f_parent = transform[i].force_to_parent(&f);
                force[i - 1] = force[i - 1].add(f_parent);
            } else if i == 1 {
                force[0].z += transform[1].force_to_parent(&f).z;
            }
        }
    }
}
