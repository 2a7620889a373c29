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

use super::constants::PlanarChainConstants;
use super::{Planar, PlanarTransform};
use crate::scalar::{seeded, Dual};
#[cfg(test)]
use crate::Real;
use crate::RobotModel;

/// The tangents of a planar motion [ω; v_x; v_y] or force [n; f_x; f_y] along K directions:
/// each component's K derivative parts (the units of the component per unit of the direction).
type PlanarTangent<const K: usize> = Planar<[f64; K]>;

/// No tangent: a constant.
#[inline(always)]
const fn no_tangent<const K: usize>() -> PlanarTangent<K> {
    Planar {
        z: [0.0; K],
        x: [0.0; K],
        y: [0.0; K],
    }
}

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
        let transform: [PlanarTransform<f64>; N] =
            std::array::from_fn(|i| chain.transform(i, sin_cos[i]));
        // θ_i = θ₀ᵢ + σ_i q_i turns along δθ_i = σ_i δq_i (exact: σ = ±1).
        let turn: [[f64; K]; N] =
            std::array::from_fn(|i| q_tangent[i].map(|dq| chain.joints[i].sign * dq));
        let base = if with_gravity {
            chain.base
        } else {
            Planar::zero()
        };
        let mut force = [Planar::<f64>::zero(); N];
        let mut force_tangent = [no_tangent::<K>(); N];
        let (mut vel_p, mut acc_p) = (Planar::<f64>::zero(), Planar::<f64>::zero());
        let (mut vel_p_tangent, mut acc_p_tangent) = (no_tangent::<K>(), no_tangent::<K>());
        for i in 0..N {
            let x = &transform[i];
            let sign = chain.joints[i].sign;
            let inertia = &chain.bodies[i];
            let d_theta = &turn[i];
            // σ q̇ and δ(σ q̇) = σ δq̇.
            let rate = v[i].re * sign;
            let rate_tangent = v[i].eps.map(|dv| dv * sign);
            if i == 0 {
                // a_1 = X a_0 + S q̈_1 with a_0 = [0; −g] constant: ω̇_1 = σ q̈_1 has no
                // tangent, and (a_x, a_y) = Rᵀ w with w = −g + ω̇_0 ρ constant, so
                // δ(a_x, a_y) = −δθ (a_x, a_y)^⊥ = δθ (a_y, −a_x).
                let [rx, ry] = x.offset;
                let (ax, ay) = x.turn_back_constant(base.x - base.z * ry, base.y + base.z * rx);
                let acc = Planar {
                    z: base.z + sign * a[i],
                    x: ax,
                    y: ay,
                };
                let acc_tangent = Planar {
                    z: [0.0; K],
                    x: d_theta.map(|dt| dt * ay),
                    y: d_theta.map(|dt| -(dt * ax)),
                };
                // Of f_1 only n_1 = Î ω̇ − h_y a_x + h_x a_y is read; δn_1 = h_x δa_y − h_y δa_x.
                force[i] = Planar {
                    z: inertia.apply(&acc).z,
                    ..Planar::zero()
                };
                force_tangent[i].z = std::array::from_fn(|k| {
                    acc_tangent.y[k] * inertia.hx - acc_tangent.x[k] * inertia.hy
                });
                // v_1 = S q̇_1 = [σ q̇_1; 0; 0], δv_1 = [σ δq̇_1; 0; 0].
                vel_p = Planar {
                    z: rate,
                    x: 0.0,
                    y: 0.0,
                };
                vel_p_tangent = Planar {
                    z: rate_tangent,
                    ..no_tangent()
                };
                acc_p = acc;
                acc_p_tangent = acc_tangent;
            } else {
                // X m of the parent's motions, and their tangents (before the joint's own terms,
                // while the primal holds X m itself).
                let mut vel = x.motion_to_child(&vel_p);
                let mut acc = x.motion_to_child(&acc_p);
                let mut vel_tangent = motion_tangent_to_child(x, d_theta, &vel, &vel_p_tangent);
                let mut acc_tangent = motion_tangent_to_child(x, d_theta, &acc, &acc_p_tangent);
                // v = X v_λ + S q̇: δω = δω_λ + σ δq̇ (v_x, v_y unchanged).
                vel.z += rate;
                for k in 0..K {
                    vel_tangent.z[k] += rate_tangent[k];
                }
                // a += v ×ₘ S q̇ = [0; v_y σ q̇; −v_x σ q̇], by the product rule:
                // δa_x += δv_y σ q̇ + v_y δ(σ q̇), δa_y −= δv_x σ q̇ + v_x δ(σ q̇);
                // a_z += σ q̈ (constant: δa_z unchanged).
                acc.x += vel.y * rate;
                acc.y -= vel.x * rate;
                acc.z += sign * a[i];
                for k in 0..K {
                    acc_tangent.x[k] += vel_tangent.y[k] * rate + vel.y * rate_tangent[k];
                    acc_tangent.y[k] -= vel_tangent.x[k] * rate + vel.x * rate_tangent[k];
                }
                // f = I a + v ×* p with the momentum p = I v (I constant: δp = I δv) and
                // v ×* p = [v_x p_y − v_y p_x; −ω p_y; ω p_x] = [ω (h · v); −ω p_y; ω p_x]
                // (the mass terms of the moment cancel), so
                // δf = I δa + [δω (h · v) + ω (h · δv); −(δω p_y + ω δp_y); δω p_x + ω δp_x].
                let momentum = inertia.apply(&vel);
                let velocity_product = vel.cross_force(&momentum);
                force[i] = inertia.apply(&acc).add(velocity_product);
                let h_dot_v = inertia.hx * vel.x + inertia.hy * vel.y;
                let mut f_tangent = no_tangent::<K>();
                for k in 0..K {
                    let dv = Planar {
                        z: vel_tangent.z[k],
                        x: vel_tangent.x[k],
                        y: vel_tangent.y[k],
                    };
                    let da = Planar {
                        z: acc_tangent.z[k],
                        x: acc_tangent.x[k],
                        y: acc_tangent.y[k],
                    };
                    let dp = inertia.apply(&dv);
                    let i_da = inertia.apply(&da);
                    let h_dot_dv = inertia.hx * dv.x + inertia.hy * dv.y;
                    f_tangent.z[k] = i_da.z + dv.z * h_dot_v + vel.z * h_dot_dv;
                    f_tangent.x[k] = i_da.x - (dv.z * momentum.y + vel.z * dp.y);
                    f_tangent.y[k] = i_da.y + (dv.z * momentum.x + vel.z * dp.x);
                }
                force_tangent[i] = f_tangent;
                vel_p = vel;
                acc_p = acc;
                vel_p_tangent = vel_tangent;
                acc_p_tangent = acc_tangent;
            }
        }
        let mut tau = [Dual::<K>::constant(0.0); N];
        for i in (0..N).rev() {
            let (f, f_tangent) = (force[i], force_tangent[i]);
            // τ = σ n + b q̇ + J q̈: δτ = σ δn + b δq̇ (b, J, q̈ constant).
            let damping = chain.damping[i];
            tau[i] = seeded(
                f.z * chain.joints[i].sign + v[i].re * damping + a[i] * chain.armature[i],
                std::array::from_fn(|k| {
                    f_tangent.z[k] * chain.joints[i].sign + v[i].eps[k] * damping
                }),
            );
            if i >= 1 {
                let f_parent = transform[i].force_to_parent(&f);
                let tangent =
                    force_tangent_to_parent(&transform[i], &turn[i], &f_parent, &f_tangent);
                if i > 1 {
                    force[i - 1] = force[i - 1].add(f_parent);
                    let parent = &mut force_tangent[i - 1];
                    for k in 0..K {
                        parent.z[k] += tangent.z[k];
                        parent.x[k] += tangent.x[k];
                        parent.y[k] += tangent.y[k];
                    }
                } else {
                    // The first body keeps its moment only.
                    force[0].z += f_parent.z;
                    for k in 0..K {
                        force_tangent[0].z[k] += tangent.z[k];
                    }
                }
            }
        }
        tau
    }
}

/// The tangent of X m, a parent motion m = [ω; v] of tangent `parent` in the child frame, whose
/// primal `child` = X m = [ω; Rᵀ u] (u = v + ω ρ, ρ = (−r_y, r_x)), the joint turning along
/// `d_theta`: δω unchanged, δu = δv + δω ρ (r constant) and
/// δ(Rᵀ u) = Rᵀ δu − δθ (Rᵀ u)^⊥ = Rᵀ δu + δθ (child_y, −child_x).
#[inline(always)]
fn motion_tangent_to_child<const K: usize>(
    x: &PlanarTransform<f64>,
    d_theta: &[f64; K],
    child: &Planar<f64>,
    parent: &PlanarTangent<K>,
) -> PlanarTangent<K> {
    let [rx, ry] = x.offset;
    let mut tangent = no_tangent::<K>();
    for k in 0..K {
        let (ux, uy) = (
            parent.x[k] - parent.z[k] * ry,
            parent.y[k] + parent.z[k] * rx,
        );
        let (tx, ty) = x.turn_back(ux, uy);
        tangent.z[k] = parent.z[k];
        tangent.x[k] = tx + d_theta[k] * child.y;
        tangent.y[k] = ty - d_theta[k] * child.x;
    }
    tangent
}

/// The tangent of Xᵀ f, a child force f = [n; f_xy] of tangent `child` about the parent's
/// origin, whose primal `parent` = Xᵀ f = [n + r × R f_xy; R f_xy], the joint turning along
/// `d_theta`: δ(R f_xy) = R δf_xy + δθ (R f_xy)^⊥ = R δf_xy + δθ (−parent_y, parent_x) and
/// δn' = δn + r × δ(R f_xy) (r constant).
#[inline(always)]
fn force_tangent_to_parent<const K: usize>(
    x: &PlanarTransform<f64>,
    d_theta: &[f64; K],
    parent: &Planar<f64>,
    child: &PlanarTangent<K>,
) -> PlanarTangent<K> {
    let [rx, ry] = x.offset;
    let mut tangent = no_tangent::<K>();
    for k in 0..K {
        let (tx, ty) = x.turn(child.x[k], child.y[k]);
        let (dx, dy) = (tx - d_theta[k] * parent.y, ty + d_theta[k] * parent.x);
        tangent.z[k] = child.z[k] + dy * rx - dx * ry;
        tangent.x[k] = dx;
        tangent.y[k] = dy;
    }
    tangent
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
            crate::planar::paper_slave(),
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
