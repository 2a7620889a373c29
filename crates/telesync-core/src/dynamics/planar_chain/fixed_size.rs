//! The planar articulated-body forward dynamics of [`super::articulated_body_forward_dynamics`]
//! for a chain of N joints known when compiled, in f64 on the stack: the simulated plant's
//! kernel, called four times per RK4 step.
//!
//! The recursion and its operations are the general kernel's, in the same order, so q̈ is the
//! same to the last bit (`tests/planar_chain.rs` checks it). What differs is where the numbers
//! live: the model's constants that every call reads (each body's rigid inertia m, h = m c,
//! Î = I_zz + m |c|²; the joints' geometry, friction and rotor inertia; gravity) are gathered
//! once into [`PlanarArticulatedBody`], and the per-body scratch is a fixed-size array instead
//! of `RobotData`'s vectors, so that the loops unroll and carry no index checks. The inward
//! pass carries each body's contribution to its parent in locals rather than in the parent's
//! slot.

use super::{signed, Planar, PlanarInertia, PlanarTransform, RigidInertia};
use crate::model::PlanarJoint;
use crate::{ModelError, RobotModel};

/// The constants of the planar articulated-body algorithm for a chain of N joints.
#[derive(Debug, Clone)]
pub struct PlanarArticulatedBody<const N: usize> {
    joints: [PlanarJoint; N],
    /// Each body's rigid inertia about its frame's origin.
    bodies: [RigidInertia<f64>; N],
    /// Rotor inertia J_i (kg·m²) and viscous friction b_i (N·m·s/rad) of each joint.
    armature: [f64; N],
    damping: [f64; N],
    /// The base's acceleration [0; −g_x; −g_y] (m/s²).
    base: Planar<f64>,
}

impl Planar<f64> {
    const ZERO: Self = Self {
        z: 0.0,
        x: 0.0,
        y: 0.0,
    };
}

impl<const N: usize> PlanarArticulatedBody<N> {
    /// The kernel of `model`, or `None` unless it is a planar chain
    /// ([`RobotModel::is_planar`]) of N joints.
    pub fn of(model: &RobotModel) -> Option<Self> {
        let chain = model.planar_chain()?;
        if model.dof() != N || chain.joints.len() != N {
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

    /// q̈ = M⁻¹ (τ − C v − B v − G) (rad/s², N) at joint positions q (rad), velocities v (rad/s)
    /// and torques τ (N·m). Fails, naming the joint, where the articulated inertia about a joint
    /// axis is not positive.
    pub fn forward_dynamics(
        &self,
        q: &[f64; N],
        v: &[f64; N],
        tau: &[f64; N],
    ) -> Result<[f64; N], ModelError> {
        // Outward: transforms, velocity-product accelerations c and bias forces p.
        let mut transform = [PlanarTransform {
            cos: 1.0,
            sin: 0.0,
            offset: [0.0; 2],
        }; N];
        let mut bias_acceleration = [Planar::ZERO; N];
        let mut bias_force = [Planar::ZERO; N];
        let mut vel_p = Planar::ZERO;
        for i in 0..N {
            let planar = &self.joints[i];
            let x = PlanarTransform::of(planar, q[i].sin_cos());
            let rate = signed(planar.sign, v[i]);
            let mut vel = x.motion_to_child(&vel_p);
            vel.z += rate;
            bias_acceleration[i] = Planar {
                z: 0.0,
                x: vel.y * rate,
                y: -(vel.x * rate),
            };
            bias_force[i] = vel.cross_force(&self.bodies[i].apply(&vel));
            transform[i] = x;
            vel_p = vel;
        }
        // Inward: articulated inertias I^A and bias forces p^A, each body's share carried to
        // its parent; U / σ, 1 / D and u kept for the last pass.
        let mut u_column = [Planar::ZERO; N];
        let mut inv_d = [0.0; N];
        let mut u = [0.0; N];
        let (mut inertia_in, mut force_in) = (PlanarInertia::zero(), Planar::ZERO);
        for i in (0..N).rev() {
            let planar = &self.joints[i];
            let mut ia = PlanarInertia::rigid(&self.bodies[i]);
            let mut pa = bias_force[i];
            if i + 1 < N {
                ia.add_assign(&inertia_in);
                pa = pa.add(force_in);
            }
            // U = I^A S = σ [a; b]; D = Sᵀ U + J = a + J (σ² = 1); u = τ − b q̇ − Sᵀ p^A.
            let column = Planar {
                z: ia.a,
                x: ia.bx,
                y: ia.by,
            };
            let d = ia.a + self.armature[i];
            if !(d > 0.0) {
                return Err(ModelError::NotPositiveDefinite { index: i, pivot: d });
            }
            let inv = d.recip();
            let ui = tau[i] - v[i] * self.damping[i] - signed(planar.sign, pa.z);
            u_column[i] = column;
            inv_d[i] = inv;
            u[i] = ui;
            if i == 0 {
                break;
            }
            // I^a = I^A − U Uᵀ / D (U Uᵀ = column columnᵀ), p^a = p^A + I^a c + U u / D.
            let scaled = Planar {
                z: column.z * inv,
                x: column.x * inv,
                y: column.y * inv,
            };
            let reduced = PlanarInertia {
                a: ia.a - column.z * scaled.z,
                bx: ia.bx - column.x * scaled.z,
                by: ia.by - column.y * scaled.z,
                kxx: ia.kxx - column.x * scaled.x,
                kxy: ia.kxy - column.x * scaled.y,
                kyy: ia.kyy - column.y * scaled.y,
            };
            let su = signed(planar.sign, ui);
            let pa = pa.add(reduced.apply(&bias_acceleration[i])).add(Planar {
                z: scaled.z * su,
                x: scaled.x * su,
                y: scaled.y * su,
            });
            inertia_in = reduced.in_parent(&transform[i]);
            force_in = transform[i].force_to_parent(&pa);
        }
        // Outward: accelerations from the base's [0; −g], and q̈.
        let mut qdd = [0.0; N];
        let mut acc_p = self.base;
        for i in 0..N {
            let acc = transform[i]
                .motion_to_child(&acc_p)
                .add(bias_acceleration[i]);
            let column = &u_column[i];
            let u_dot_a = column.z * acc.z + column.x * acc.x + column.y * acc.y;
            qdd[i] = (u[i] - signed(self.joints[i].sign, u_dot_a)) * inv_d[i];
            acc_p = Planar {
                z: acc.z + signed(self.joints[i].sign, qdd[i]),
                ..acc
            };
        }
        Ok(qdd)
    }
}
