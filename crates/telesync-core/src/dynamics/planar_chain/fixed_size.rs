//! The planar articulated-body forward dynamics of [`super::articulated_body_forward_dynamics`]
//! for a chain of N joints known when compiled, in f64 on the stack: the simulated plant's
//! kernel, called four times per RK4 step.
//!
//! The recursion and its floating-point operations are the general kernel's, in the same
//! order, so q̈ is the same to the last bit (`tests/planar_fixed_size.rs` checks it). What
//! differs is where the numbers live and what is done once:
//! - the model's constants that every call reads (each body's rigid inertia m, h = m c,
//!   Î = I_zz + m |c|²; the joints' geometry, friction and rotor inertia; gravity) are gathered
//!   when the kernel is made;
//! - so is what the last body contributes that depends on them only: its articulated inertia
//!   is its rigid one, so U, D, 1 / D and I^a = I^A − U Uᵀ / D are constants;
//! - σ x is the product by σ = ±1 (exact: the same bits as the negation or x itself) rather
//!   than a branch;
//! - the per-body quantities live in fixed-size arrays rather than `RobotData`'s vectors, so
//!   that the loops unroll and carry no index checks, and the inward pass carries each body's
//!   share to its parent in locals.
//!
//! It reads the model's bodies, friction and rotor inertia when made: a model edited after
//! that needs a new kernel.

use super::constants::PlanarChainConstants;
use super::{Planar, PlanarInertia, PlanarTransform, RigidInertia};
use crate::{ModelError, RobotModel};

/// The constants of the planar articulated-body algorithm for a chain of N joints.
#[derive(Debug, Clone)]
pub struct PlanarArticulatedBody<const N: usize> {
    /// The chain's constants.
    chain: PlanarChainConstants<N>,
    /// The last body's U / σ, D, 1 / D, U / (σ D) and I^a.
    tip: Tip,
}

/// What the last body's articulated inertia (its rigid one) gives.
#[derive(Debug, Clone, Copy)]
struct Tip {
    column: Planar<f64>,
    d: f64,
    inv_d: f64,
    scaled: Planar<f64>,
    reduced: PlanarInertia<f64>,
}

impl Tip {
    fn of(body: &RigidInertia<f64>, armature: f64) -> Self {
        let ia = PlanarInertia::<f64>::rigid(body);
        let column = Planar {
            z: ia.a,
            x: ia.bx,
            y: ia.by,
        };
        let d = ia.a + armature;
        let inv_d = d.recip();
        let scaled = Planar {
            z: column.z * inv_d,
            x: column.x * inv_d,
            y: column.y * inv_d,
        };
        Self {
            column,
            d,
            inv_d,
            scaled,
            reduced: reduce(&ia, &column, &scaled),
        }
    }
}

/// I^a = I^A − U Uᵀ / D, with column = U / σ and scaled = U / (σ D) (σ² = 1).
#[inline(always)]
fn reduce(
    ia: &PlanarInertia<f64>,
    column: &Planar<f64>,
    scaled: &Planar<f64>,
) -> PlanarInertia<f64> {
    PlanarInertia {
        a: ia.a - column.z * scaled.z,
        bx: ia.bx - column.x * scaled.z,
        by: ia.by - column.y * scaled.z,
        kxx: ia.kxx - column.x * scaled.x,
        kxy: ia.kxy - column.x * scaled.y,
        kyy: ia.kyy - column.y * scaled.y,
    }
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
        let chain = PlanarChainConstants::of(model)?;
        let tip = Tip::of(&chain.bodies[N - 1], chain.armature[N - 1]);
        Some(Self { chain, tip })
    }

    /// q̈ = M⁻¹ (τ − C v − B v − G) (rad/s², N) at joint positions q (rad), velocities v (rad/s)
    /// and torques τ (N·m). Fails, naming the joint, where the articulated inertia about a joint
    /// axis is not positive.
    #[inline]
    pub fn forward_dynamics(
        &self,
        q: &[f64; N],
        v: &[f64; N],
        tau: &[f64; N],
    ) -> Result<[f64; N], ModelError> {
        let mut sin_cos = [(0.0, 1.0); N];
        for i in 0..N {
            sin_cos[i] = q[i].sin_cos();
        }
        self.forward_dynamics_at(&sin_cos, v, tau)
    }

    /// [`Self::forward_dynamics`] at the joints' (sin q, cos q) rather than q, as
    /// [`crate::kinematics::forward_kinematics`] leaves them in `data.sin_cos`.
    #[inline(always)]
    pub fn forward_dynamics_at(
        &self,
        sin_cos: &[(f64, f64); N],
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
            let x = self.chain.transform(i, sin_cos[i]);
            let rate = self.chain.joints[i].sign * v[i];
            let mut vel = x.motion_to_child(&vel_p);
            vel.z += rate;
            bias_acceleration[i] = Planar {
                z: 0.0,
                x: vel.y * rate,
                y: -(vel.x * rate),
            };
            bias_force[i] = vel.cross_force(&self.chain.bodies[i].apply(&vel));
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
            let sign = self.chain.joints[i].sign;
            let tip = i + 1 == N;
            let mut pa = bias_force[i];
            // U = I^A S = σ [a; b]; D = Sᵀ U + J = a + J (σ² = 1).
            let (ia, column, d) = if tip {
                let rigid = PlanarInertia::rigid(&self.chain.bodies[i]);
                (rigid, self.tip.column, self.tip.d)
            } else {
                let mut ia = PlanarInertia::rigid(&self.chain.bodies[i]);
                ia.add_assign(&inertia_in);
                pa = pa.add(force_in);
                let column = Planar {
                    z: ia.a,
                    x: ia.bx,
                    y: ia.by,
                };
                (ia, column, ia.a + self.chain.armature[i])
            };
            if !(d > 0.0) {
                return Err(ModelError::NotPositiveDefinite { index: i, pivot: d });
            }
            let inv = if tip { self.tip.inv_d } else { d.recip() };
            // u = τ − b q̇ − Sᵀ p^A.
            let ui = tau[i] - v[i] * self.chain.damping[i] - sign * pa.z;
            u_column[i] = column;
            inv_d[i] = inv;
            u[i] = ui;
            if i == 0 {
                break;
            }
            // I^a = I^A − U Uᵀ / D, p^a = p^A + I^a c + U u / D.
            let (scaled, reduced) = if tip {
                (self.tip.scaled, self.tip.reduced)
            } else {
                let scaled = Planar {
                    z: column.z * inv,
                    x: column.x * inv,
                    y: column.y * inv,
                };
                (scaled, reduce(&ia, &column, &scaled))
            };
            let su = sign * ui;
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
        let mut acc_p = self.chain.base;
        for i in 0..N {
            let sign = self.chain.joints[i].sign;
            let acc = transform[i]
                .motion_to_child(&acc_p)
                .add(bias_acceleration[i]);
            let column = &u_column[i];
            let u_dot_a = column.z * acc.z + column.x * acc.x + column.y * acc.y;
            qdd[i] = (u[i] - sign * u_dot_a) * inv_d[i];
            acc_p = Planar {
                z: acc.z + sign * qdd[i],
                ..acc
            };
        }
        Ok(qdd)
    }
}
