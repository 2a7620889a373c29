//! The planar inverse dynamics at constant accelerations of
//! [`super::inverse_dynamics_at_constant_acceleration`] for a chain of N joints known when
//! compiled, on the stack, twice: on dual numbers (`PlanarInverseDynamics::at_constant_acceleration`,
//! the reference, compiled for the tests), and as the primal in `f64` with its forward-mode
//! tangents written out by hand ([`PlanarInverseDynamics::tangents_at_constant_acceleration`],
//! the pass along the sensitivities', once a tick).
//!
//! The dual-number kernel's recursion and floating-point operations are the general kernel's, in
//! the same order, so τ and its derivative parts are the same to the last bit (the tests check
//! it). What differs, as in [`super::PlanarMassMatrixAndBias`]:
//! - the model's constants that every call reads (each body's rigid inertia m, h = m c,
//!   Î = I_zz + m |c|², which the general kernel forms at every call; the joints' geometry,
//!   friction and rotor inertia; gravity) are gathered when the kernel is made;
//! - σ x is the product by σ = ±1 (exact: the same bits as the negation or x itself) rather
//!   than a branch;
//! - the transforms and forces live in fixed-size arrays rather than `RobotData`'s scratch, so
//!   that the loops unroll and carry no index checks.
//!
//! # The tangents
//!
//! Along a direction (δq, δq̇) (q̈ held constant), every quantity x of the recursion has a
//! tangent δx; the primal is the dual kernel's value part, by the same operations (so the same
//! bits), and the tangents use what the generic dual code cannot see:
//! - the model's constants (r, m, h, Î, σ, b, J, gravity) have no tangent: a product with one
//!   is the product of the tangent, no product rule;
//! - joint i's rotation R = R(θ), θ = θ₀ + σ q, turns along δθ = σ δq, and
//!   d R(θ)/dθ u = R(θ) u^⊥ with u^⊥ = (−u_y, u_x) (the quarter turn, which commutes with R):
//!   δ(R u) = R δu + δθ (R u)^⊥ and δ(Rᵀ u) = Rᵀ δu − δθ (Rᵀ u)^⊥, the R u and Rᵀ u those the
//!   primal already holds; so sin θ and cos θ carry no tangents of their own;
//! - of the velocity product v ×* I v, the moment's mass terms cancel:
//!   v_x (m v_y + h_x ω) − v_y (m v_x − h_y ω) = ω (h · v).
//!
//! Only the products of two varying quantities (ω v, v ×ₘ S q̇, v ×* I v) need the product rule.
//! The tangents are the dual kernel's derivative parts in exact arithmetic, not to the last bit
//! (the tests check them against it, and against finite differences of the `f64` primal).
//!
//! It reads the model's bodies, friction and rotor inertia when made: a model edited after
//! that needs a new kernel.

use std::ops::{Add, Mul, Sub};

use super::constants::PlanarChainConstants;
use super::{Planar, PlanarTransform};
use crate::lanes::F64x2;
use crate::scalar::{seeded, Dual};
#[cfg(test)]
use crate::Real;
use crate::RobotModel;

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
    /// force, then with its outboard bodies'). The reference of
    /// [`Self::tangents_at_constant_acceleration`], compiled for the tests.
    #[cfg(test)]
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

    /// τ = ID(q, v, a) (N·m) and its tangents along K directions, as dual numbers: what
    /// `Self::at_constant_acceleration` gives on dual numbers q and v (q̈ held constant), the
    /// primal by the same operations (the same bits) and the tangents written out by hand (the
    /// module documentation; the same numbers in exact arithmetic).
    ///
    /// At the joints' (sin q, cos q) `sin_cos` (primal), the joint directions `q_tangent[i][k]`
    /// (δq_i along direction k, rad per unit), the joint velocities `v` (rad/s, with their
    /// tangents δq̇_i in `v[i].eps`) and the accelerations `a` (rad/s², constant); gravity only if
    /// `with_gravity`. Returns τ_i with δτ_i along each direction in `eps`.
    ///
    /// The primal runs first and keeps what the tangents read ([`BodyPrimal`]); then the
    /// directions' tangents run through the whole recursion, two directions a pass on two
    /// vector lanes ([`Pair`]; when K is odd, the last pass has its second lane empty, which
    /// costs no more than that direction alone).
    #[inline(always)]
    pub(crate) fn tangents_at_constant_acceleration<const K: usize>(
        &self,
        sin_cos: &[(f64, f64); N],
        q_tangent: &[[f64; K]; N],
        v: &[Dual<K>; N],
        a: &[f64; N],
        with_gravity: bool,
    ) -> [Dual<K>; N] {
        let chain = &self.chain;
        let (primal, tau) = self.primal_at_constant_acceleration(sin_cos, v, a, with_gravity);
        let sign = |i: usize| chain.joints[i].sign;
        let mut tau_tangent = [[0.0; K]; N];
        // Two directions a pair of lanes; the last one, when K is odd, with an empty lane.
        let mut k = 0;
        while k + 2 <= K {
            let pair = |x: &dyn Fn(usize) -> f64| -> [Pair; N] {
                std::array::from_fn(|i| Pair(F64x2::new(x(i * K + k), x(i * K + k + 1))))
            };
            let q_eps = |j: usize| sign(j / K) * q_tangent[j / K][j % K];
            let v_eps = |j: usize| v[j / K].eps[j % K];
            let rate_eps = |j: usize| sign(j / K) * v[j / K].eps[j % K];
            let lanes =
                self.direction_tangents(&primal, &pair(&q_eps), &pair(&rate_eps), &pair(&v_eps));
            for i in 0..N {
                [tau_tangent[i][k], tau_tangent[i][k + 1]] = lanes[i].0.lanes();
            }
            k += 2;
        }
        if k < K {
            let lone = |x: &dyn Fn(usize) -> f64| -> [Pair; N] {
                std::array::from_fn(|i| Pair(F64x2::new(x(i), 0.0)))
            };
            let d_theta = lone(&|i| sign(i) * q_tangent[i][k]);
            let d_rate = lone(&|i| sign(i) * v[i].eps[k]);
            let d_velocity = lone(&|i| v[i].eps[k]);
            let lanes = self.direction_tangents(&primal, &d_theta, &d_rate, &d_velocity);
            for i in 0..N {
                tau_tangent[i][k] = lanes[i].0.lanes()[0];
            }
        }
        std::array::from_fn(|i| seeded(tau[i], tau_tangent[i]))
    }

    /// The tangents δτ (N·m per unit) of one lane's directions (one direction for `f64`, two
    /// for [`Pair`]; the kernel runs on pairs), at the primal `primal`: δθ_i = σ_i δq_i `d_theta`, δ(σ_i q̇_i) = σ_i δq̇_i
    /// `d_rate` and δq̇_i `d_velocity` of each joint. The derivation is in the comments; each
    /// lane does the scalar operations.
    #[inline(always)]
    fn direction_tangents<L: Lane>(
        &self,
        primal: &[BodyPrimal; N],
        d_theta: &[L; N],
        d_rate: &[L; N],
        d_velocity: &[L; N],
    ) -> [L; N] {
        let chain = &self.chain;
        let c = L::splat;
        let zero = || Planar {
            z: c(0.0),
            x: c(0.0),
            y: c(0.0),
        };
        // Outward: δv_i = [δω; δv_x; δv_y] and δa_i, in body i's frame.
        let mut force_tangent: [Planar<L>; N] = std::array::from_fn(|_| zero());
        let (mut dv_p, mut da_p) = (zero(), zero());
        for i in 0..N {
            let body = &primal[i];
            let inertia = &chain.bodies[i];
            let (d_theta, d_rate) = (d_theta[i], d_rate[i]);
            if i == 0 {
                // v_1 = S q̇_1 = [σ q̇_1; 0; 0]: δv_1 = [σ δq̇_1; 0; 0]. a_1 = X a_0 + S q̈_1
                // with a_0 = [0; −g] constant: ω̇_1 = σ q̈_1 has no tangent and
                // (a_x, a_y) = Rᵀ w, w constant, so δ(a_x, a_y) = −δθ (a_x, a_y)^⊥
                // = δθ (a_y, −a_x). Of f_1 only n_1 = Î ω̇ − h_y a_x + h_x a_y is read:
                // δn_1 = h_x δa_y − h_y δa_x.
                let (dax, day) = (d_theta * c(body.acc.y), d_theta * c(-body.acc.x));
                force_tangent[0].z = c(inertia.hx) * day - c(inertia.hy) * dax;
                dv_p = Planar {
                    z: d_rate,
                    ..zero()
                };
                da_p = Planar {
                    z: c(0.0),
                    x: dax,
                    y: day,
                };
                continue;
            }
            let (vel, rate) = (&body.vel, c(body.rate));
            let (vx, vy, omega) = (c(vel.x), c(vel.y), c(vel.z));
            // X m = [ω; Rᵀ u], u = v + ω ρ: δu = δv + δω ρ (ρ constant) and
            // δ(Rᵀ u) = Rᵀ δu − δθ (Rᵀ u)^⊥ = Rᵀ δu + δθ ((Rᵀ u)_y, −(Rᵀ u)_x), the primal
            // Rᵀ u being v_x, v_y (the joint adds to ω only) and a⁰ (a before v ×ₘ S q̇).
            let x = &body.transform;
            let (cos, sin) = (c(x.cos), c(x.sin));
            let [rx, ry] = x.offset;
            let (rx, ry) = (c(rx), c(ry));
            let (ux, uy) = (dv_p.x - dv_p.z * ry, dv_p.y + dv_p.z * rx);
            let dvx = (cos * ux + sin * uy) + d_theta * vy;
            let dvy = (cos * uy - sin * ux) - d_theta * vx;
            // ω = ω_λ + σ q̇: δω = δω_λ + σ δq̇.
            let d_omega = dv_p.z + d_rate;
            let (wx, wy) = (da_p.x - da_p.z * ry, da_p.y + da_p.z * rx);
            let (ax0, ay0) = body.acc_from_parent;
            // a += v ×ₘ S q̇ = [0; v_y σ q̇; −v_x σ q̇], by the product rule; ω̇ = ω̇_λ + σ q̈
            // (δω̇ = δω̇_λ).
            let dax = ((cos * wx + sin * wy) + d_theta * c(ay0)) + (dvy * rate + vy * d_rate);
            let day = ((cos * wy - sin * wx) - d_theta * c(ax0)) - (dvx * rate + vx * d_rate);
            let daz = da_p.z;
            // f = I a + v ×* I v = [Î ω̇ − h_y a_x + h_x a_y + ω (h · v);
            //                       m a_x − h_y ω̇ − ω p_y; m a_y + h_x ω̇ + ω p_x]
            // with the momentum p = I v = [·; m v_x − h_y ω; m v_y + h_x ω] (the mass terms
            // of the moment cancel: v_x p_y − v_y p_x = ω (h · v)). With δp = I δv
            // (I constant), A = δa_x − ω δv_y, B = δa_y + ω δv_x, P_x = p_x − ω h_y and
            // P_y = p_y + ω h_x:
            // δf = [Î δω̇ + h_x B − h_y A + δω (h · v); m A − h_y δω̇ − δω P_y;
            //       m B + h_x δω̇ + δω P_x].
            let along_x = dax - omega * dvy;
            let along_y = day + omega * dvx;
            let (mass, hx, hy) = (c(inertia.mass), c(inertia.hx), c(inertia.hy));
            force_tangent[i] = Planar {
                z: c(inertia.about_origin) * daz + hx * along_y - hy * along_x
                    + d_omega * c(body.h_dot_v),
                x: mass * along_x - hy * daz - d_omega * c(body.momentum_y),
                y: mass * along_y + hx * daz + d_omega * c(body.momentum_x),
            };
            dv_p = Planar {
                z: d_omega,
                x: dvx,
                y: dvy,
            };
            da_p = Planar {
                z: daz,
                x: dax,
                y: day,
            };
        }
        // Inward: δτ = σ δn + b δq̇ (b, J, q̈ constant); Xᵀ f = [n + r × R f; R f] goes to the
        // parent with δ(R f) = R δf + δθ (R f)^⊥ and δ(r × R f) = r × δ(R f) (r constant),
        // the primal R f being the body's force in its parent's frame.
        let mut tau_tangent: [L; N] = [c(0.0); N];
        for i in (0..N).rev() {
            let body = &primal[i];
            let df = force_tangent[i];
            tau_tangent[i] = df.z * c(chain.joints[i].sign) + d_velocity[i] * c(chain.damping[i]);
            if i == 0 {
                continue;
            }
            let x = &body.transform;
            if i > 1 {
                let (cos, sin) = (c(x.cos), c(x.sin));
                let [rx, ry] = x.offset;
                let (fx, fy) = body.force_in_parent;
                let dx = (cos * df.x - sin * df.y) - d_theta[i] * c(fy);
                let dy = (sin * df.x + cos * df.y) + d_theta[i] * c(fx);
                let parent = &mut force_tangent[i - 1];
                parent.z = parent.z + (df.z + dy * c(rx) - dx * c(ry));
                parent.x = parent.x + dx;
                parent.y = parent.y + dy;
            } else {
                // The first body keeps its moment only: r × R δf = (Rᵀ r) × δf (a turn keeps
                // the cross product) and r × (R f)^⊥ = r · R f, so
                // δn' = δn + (Rᵀ r) × δf + δθ r · R f.
                let (ox, oy) = body.offset_in_child;
                force_tangent[0].z = force_tangent[0].z
                    + (df.z
                        + (c(ox) * df.y - c(oy) * df.x)
                        + d_theta[i] * c(body.offset_dot_force));
            }
        }
        tau_tangent
    }

    /// The primal of [`Self::tangents_at_constant_acceleration`]: τ (N·m), by the operations of
    /// the dual kernel's value parts in the same order (the same bits), and each body's
    /// quantities the tangents read.
    #[inline(always)]
    fn primal_at_constant_acceleration<const K: usize>(
        &self,
        sin_cos: &[(f64, f64); N],
        v: &[Dual<K>; N],
        a: &[f64; N],
        with_gravity: bool,
    ) -> ([BodyPrimal; N], [f64; N]) {
        let chain = &self.chain;
        let base = if with_gravity {
            chain.base
        } else {
            Planar::zero()
        };
        let mut primal = [BodyPrimal::default(); N];
        let mut force = [Planar::<f64>::zero(); N];
        let (mut vel_p, mut acc_p) = (Planar::<f64>::zero(), Planar::<f64>::zero());
        for i in 0..N {
            let x = chain.transform(i, sin_cos[i]);
            let sign = chain.joints[i].sign;
            let rate = v[i].re * sign;
            let inertia = &chain.bodies[i];
            let body = &mut primal[i];
            body.transform = x;
            body.rate = rate;
            if i == 0 {
                let [rx, ry] = x.offset;
                let (ax, ay) = x.turn_back_constant(base.x - base.z * ry, base.y + base.z * rx);
                let acc = Planar {
                    z: base.z + sign * a[i],
                    x: ax,
                    y: ay,
                };
                force[i] = Planar {
                    z: inertia.apply(&acc).z,
                    ..Planar::zero()
                };
                vel_p = Planar {
                    z: rate,
                    x: 0.0,
                    y: 0.0,
                };
                acc_p = acc;
            } else {
                let mut vel = x.motion_to_child(&vel_p);
                let mut acc = x.motion_to_child(&acc_p);
                body.acc_from_parent = (acc.x, acc.y);
                vel.z += rate;
                // v ×ₘ S q̇ = [0; v_y σ q̇; −v_x σ q̇].
                acc.x += vel.y * rate;
                acc.y -= vel.x * rate;
                acc.z += sign * a[i];
                let momentum = inertia.apply(&vel);
                force[i] = inertia.apply(&acc).add(vel.cross_force(&momentum));
                body.h_dot_v = inertia.hx * vel.x + inertia.hy * vel.y;
                body.momentum_x = momentum.x - vel.z * inertia.hy;
                body.momentum_y = momentum.y + vel.z * inertia.hx;
                vel_p = vel;
                acc_p = acc;
            }
            body.vel = vel_p;
            body.acc = acc_p;
        }
        let mut tau = [0.0; N];
        for i in (0..N).rev() {
            let f = force[i];
            tau[i] =
                f.z * chain.joints[i].sign + v[i].re * chain.damping[i] + a[i] * chain.armature[i];
            if i >= 1 {
                let x = primal[i].transform;
                let f_parent = x.force_to_parent(&f);
                let body = &mut primal[i];
                body.force_in_parent = (f_parent.x, f_parent.y);
                let [rx, ry] = x.offset;
                body.offset_in_child = x.turn_back(rx, ry);
                body.offset_dot_force = rx * f_parent.x + ry * f_parent.y;
                if i > 1 {
                    force[i - 1] = force[i - 1].add(f_parent);
                } else {
                    force[0].z += f_parent.z;
                }
            }
        }
        (primal, tau)
    }
}

/// A lane of the tangents: one direction (`f64`) or two ([`Pair`]), each lane the scalar
/// operations.
trait Lane: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> {
    /// The primal or constant x in every lane.
    fn splat(x: f64) -> Self;
}

impl Lane for f64 {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
}

/// Two directions' tangents under one vector instruction.
#[derive(Debug, Clone, Copy)]
struct Pair(F64x2);

impl Lane for Pair {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Pair(F64x2::splat(x))
    }
}

impl Add for Pair {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Pair(self.0.add(o.0))
    }
}

impl Sub for Pair {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Pair(self.0.sub(o.0))
    }
}

impl Mul for Pair {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        Pair(self.0.mul(o.0))
    }
}

/// What the tangents of one body read of the primal recursion, in the body's frame (the
/// transform's in its parent's).
#[derive(Debug, Clone, Copy)]
struct BodyPrimal {
    /// The joint's transform X.
    transform: PlanarTransform<f64>,
    /// σ q̇ (rad/s).
    rate: f64,
    /// v = [ω; v_x; v_y] (rad/s, m/s) and a = [ω̇; a_x; a_y] (rad/s², m/s²).
    vel: Planar<f64>,
    acc: Planar<f64>,
    /// (a_x, a_y) of X a_λ, before the velocity product v ×ₘ S q̇ (m/s²).
    acc_from_parent: (f64, f64),
    /// h · v (kg·m²/s), and P_x = p_x − ω h_y, P_y = p_y + ω h_x of the momentum p = I v
    /// (kg·m/s).
    h_dot_v: f64,
    momentum_x: f64,
    momentum_y: f64,
    /// R f (N) of the body's force with its outboard bodies', in the parent's frame; the offset
    /// r in the body's frame, Rᵀ r (m); and r · R f (N·m).
    force_in_parent: (f64, f64),
    offset_in_child: (f64, f64),
    offset_dot_force: f64,
}

impl Default for BodyPrimal {
    fn default() -> Self {
        Self {
            transform: PlanarTransform {
                cos: 1.0,
                sin: 0.0,
                offset: [0.0; 2],
            },
            rate: 0.0,
            vel: Planar::zero(),
            acc: Planar::zero(),
            acc_from_parent: (0.0, 0.0),
            h_dot_v: 0.0,
            momentum_x: 0.0,
            momentum_y: 0.0,
            force_in_parent: (0.0, 0.0),
            offset_in_child: (0.0, 0.0),
            offset_dot_force: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
    use proptest::prelude::*;

    use super::*;
    use crate::dynamics::rnea;
    use crate::{Inertial, Joint, RobotData};

    /// One random link: its joint frame's offset in the parent (with an out-of-plane z) and turn
    /// θ₀ about z (none for some), the axis sign, mass, 3-D centre of mass, I_zz (with
    /// I_xx = 0.6 I_zz, I_yy = 0.7 I_zz: the triangle inequality holds), viscous
    /// friction and rotor inertia.
    type Link = ([f64; 3], Option<f64>, bool, f64, [f64; 3], f64, f64, f64);

    fn link() -> impl Strategy<Value = Link> {
        (
            prop::array::uniform3(-0.3..0.3f64),
            prop::option::of(-3.1..3.1f64),
            any::<bool>(),
            0.05..2.0f64,
            prop::array::uniform3(-0.2..0.2f64),
            0.001..0.05f64,
            0.0..0.5f64,
            0.0..0.1f64,
        )
    }

    /// The planar chain of `links` under `gravity` (m/s², its z component too: the kernel reads
    /// the in-plane part only).
    fn chain_of(links: &[Link], gravity: [f64; 3]) -> RobotModel {
        let joints = links
            .iter()
            .enumerate()
            .map(
                |(i, &(offset, turn, up, mass, com, izz, damping, armature))| {
                    let origin = Isometry3::from_parts(
                        Translation3::from(Vector3::from(offset)),
                        UnitQuaternion::from_euler_angles(0.0, 0.0, turn.unwrap_or(0.0)),
                    );
                    let body = Inertial {
                        mass,
                        com: Vector3::from(com),
                        inertia: Matrix3::from_diagonal(&Vector3::new(0.6 * izz, 0.7 * izz, izz)),
                    };
                    let axis = if up { Vector3::z() } else { -Vector3::z() };
                    Joint::revolute(format!("joint{i}"), origin, axis, body)
                        .unwrap()
                        .with_damping(damping)
                        .unwrap()
                        .with_armature(armature)
                        .unwrap()
                },
            )
            .collect();
        let tool = Isometry3::translation(0.1, 0.0, 0.0);
        let gravity = Vector3::from(gravity);
        RobotModel::new("random", "base", "tool", joints, tool, gravity).unwrap()
    }

    /// A state of N joints and K directions: q (rad), q̇ (rad/s), q̈ (rad/s²), and the
    /// directions' δq (rad) and δq̇ (rad/s), δ[i][k] of joint i along direction k.
    type State<const N: usize, const K: usize> =
        ([f64; N], [f64; N], [f64; N], [[f64; K]; N], [[f64; K]; N]);

    fn state<const N: usize, const K: usize>() -> impl Strategy<Value = State<N, K>> {
        let vector = |r: f64| prop::array::uniform::<_, N>(-r..r);
        let directions = || prop::array::uniform::<_, N>(prop::array::uniform::<_, K>(-1.0..1.0));
        (
            vector(3.1),
            vector(3.0),
            vector(5.0),
            directions(),
            directions(),
        )
    }

    /// The tangent kernel and the dual-number kernel at one state: (τ by the tangents, τ on
    /// dual numbers).
    fn both<const N: usize, const K: usize>(
        model: &RobotModel,
        (q, v, a, dq, dv): &State<N, K>,
        with_gravity: bool,
    ) -> ([Dual<K>; N], [Dual<K>; N]) {
        let kernel = PlanarInverseDynamics::<N>::of(model).expect("a planar chain of N joints");
        let dual_sin_cos: [(Dual<K>, Dual<K>); N] =
            std::array::from_fn(|i| seeded(q[i], dq[i]).sin_cos());
        let v: [Dual<K>; N] = std::array::from_fn(|i| seeded(v[i], dv[i]));
        let mut reference = [Dual::constant(f64::NAN); N];
        let mut force = [Planar::zero(); N];
        kernel.at_constant_acceleration(
            &dual_sin_cos,
            &v,
            a,
            with_gravity,
            &mut force,
            &mut reference,
        );
        let sin_cos = dual_sin_cos.map(|(s, c)| (s.re, c.re));
        let tangents = kernel.tangents_at_constant_acceleration(&sin_cos, dq, &v, a, with_gravity);
        (tangents, reference)
    }

    /// The primal is the dual kernel's value to the last bit, and each tangent its derivative
    /// part to 1e-13 of the largest derivative part of the torques (plus 1e-13 N·m).
    fn assert_tangents_are_the_dual_kernels<const N: usize, const K: usize>(
        model: &RobotModel,
        state: &State<N, K>,
    ) {
        for with_gravity in [true, false] {
            let (tangents, reference) = both(model, state, with_gravity);
            let scale = reference
                .iter()
                .flat_map(|t| t.eps)
                .fold(1.0, |m: f64, e| m.max(e.abs()));
            for (i, (t, r)) in tangents.iter().zip(&reference).enumerate() {
                assert_eq!(
                    t.re.to_bits(),
                    r.re.to_bits(),
                    "τ{i}, gravity {with_gravity}"
                );
                for k in 0..K {
                    let error = (t.eps[k] - r.eps[k]).abs();
                    assert!(
                        error <= 1e-13 * scale,
                        "δτ{i} along {k}: {} against {} (gravity {with_gravity}, {state:?})",
                        t.eps[k],
                        r.eps[k]
                    );
                }
            }
        }
    }

    /// Each tangent against the central difference (τ(q + h δq, q̇ + h δq̇) − τ(q − h δq,
    /// q̇ − h δq̇)) / 2h of the general `f64` inverse dynamics at q̈ held, h = 1e-6, to 1e-6 of the
    /// largest tangent (plus 1e-6 N·m).
    fn assert_tangents_are_finite_differences<const N: usize, const K: usize>(
        model: &RobotModel,
        state: &State<N, K>,
    ) {
        let (q, v, a, dq, dv) = state;
        let h = 1e-6;
        let mut data = RobotData::<f64>::new(model);
        let mut tau_at = |step: f64, k: usize, with_gravity: bool| -> Vec<f64> {
            let q: Vec<f64> = (0..N).map(|i| q[i] + step * dq[i][k]).collect();
            let v: Vec<f64> = (0..N).map(|i| v[i] + step * dv[i][k]).collect();
            rnea(model, &mut data, &q, &v, a, with_gravity);
            data.tau.as_slice().to_vec()
        };
        for with_gravity in [true, false] {
            let (tangents, _) = both(model, state, with_gravity);
            let scale = tangents
                .iter()
                .flat_map(|t| t.eps)
                .fold(1.0, |m: f64, e| m.max(e.abs()));
            for k in 0..K {
                let (plus, minus) = (tau_at(h, k, with_gravity), tau_at(-h, k, with_gravity));
                for i in 0..N {
                    let difference = (plus[i] - minus[i]) / (2.0 * h);
                    let error = (tangents[i].eps[k] - difference).abs();
                    assert!(
                        error <= 1e-6 * scale,
                        "δτ{i} along {k}: {} against the difference {difference} \
                         (gravity {with_gravity}, {state:?})",
                        tangents[i].eps[k]
                    );
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        #[test]
        fn one_joints_tangents_are_the_dual_kernels(
            links in prop::collection::vec(link(), 1),
            gravity in prop::array::uniform3(-10.0..10.0f64),
            state in state::<1, 1>(),
        ) {
            assert_tangents_are_the_dual_kernels(&chain_of(&links, gravity), &state);
        }

        #[test]
        fn two_joints_tangents_are_the_dual_kernels(
            links in prop::collection::vec(link(), 2),
            gravity in prop::array::uniform3(-10.0..10.0f64),
            state in state::<2, 2>(),
        ) {
            assert_tangents_are_the_dual_kernels(&chain_of(&links, gravity), &state);
        }

        #[test]
        fn three_joints_tangents_are_the_dual_kernels(
            links in prop::collection::vec(link(), 3),
            gravity in prop::array::uniform3(-10.0..10.0f64),
            state in state::<3, 3>(),
        ) {
            assert_tangents_are_the_dual_kernels(&chain_of(&links, gravity), &state);
        }

        #[test]
        fn five_joints_tangents_along_two_directions_are_the_dual_kernels(
            links in prop::collection::vec(link(), 5),
            gravity in prop::array::uniform3(-10.0..10.0f64),
            state in state::<5, 2>(),
        ) {
            assert_tangents_are_the_dual_kernels(&chain_of(&links, gravity), &state);
        }

        #[test]
        fn the_tangents_are_finite_differences_of_the_inverse_dynamics(
            links in prop::collection::vec(link(), 3),
            gravity in prop::array::uniform3(-10.0..10.0f64),
            state in state::<3, 3>(),
            short in prop::collection::vec(link(), 2),
            short_state in state::<2, 1>(),
        ) {
            assert_tangents_are_finite_differences(&chain_of(&links, gravity), &state);
            assert_tangents_are_finite_differences(&chain_of(&short, gravity), &short_state);
        }
    }

    /// The paper's slave (no turned joint frames, axes up) and a chain with every joint
    /// turned and about −z, at fixed states: the checks above without the random search.
    #[test]
    fn the_tangents_of_fixed_chains_are_the_dual_kernels_and_finite_differences() {
        let turned: Vec<Link> = (0..3)
            .map(|i| {
                let x = i as f64;
                (
                    [0.2 + 0.05 * x, 0.03 - 0.02 * x, 0.01],
                    Some(0.7 - 0.9 * x),
                    false,
                    0.5 + 0.4 * x,
                    [0.1, 0.03 - 0.02 * x, 0.01],
                    0.01 + 0.005 * x,
                    0.1 * (x + 1.0),
                    0.003 * (x + 1.0),
                )
            })
            .collect();
        for model in [
            crate::robots::paper_slave(),
            chain_of(&turned, [0.5, -9.81, 0.3]),
        ] {
            for s in 0..8 {
                let x = |j: usize, r: f64| r * (0.7 * j as f64 + 1.1 * s as f64 + 0.3).sin();
                let state: State<3, 3> = (
                    std::array::from_fn(|i| x(i, 3.0)),
                    std::array::from_fn(|i| x(i + 3, 2.0)),
                    std::array::from_fn(|i| x(i + 6, 4.0)),
                    std::array::from_fn(|i| std::array::from_fn(|k| x(9 + 3 * i + k, 1.0))),
                    std::array::from_fn(|i| std::array::from_fn(|k| x(18 + 3 * i + k, 1.0))),
                );
                assert_tangents_are_the_dual_kernels(&model, &state);
                assert_tangents_are_finite_differences(&model, &state);
            }
        }
    }
}
