//! The dynamics of a planar chain in planar spatial algebra (Featherstone, *Rigid Body Dynamics
//! Algorithms*, 2008, § 2.16): inverse dynamics (Newton–Euler), the mass matrix
//! (composite-rigid-body) and forward dynamics (articulated-body), three numbers where the
//! general algorithms carry six.
//!
//! A chain is planar when every joint turns about ±z and every joint frame is only turned about
//! z from its parent's ([`crate::RobotModel::is_planar`], found when the model is built). Then
//! every joint axis is parallel to the base's z, every body turns about z only (ω = ω e_z) and
//! every point moves in a plane z = const. τ_i is the z component of the moment the outboard
//! bodies need about joint i's axis. Body k's centre of mass moves in its plane, so its
//! acceleration is in-plane; its angular momentum about the centre of mass is I_c ω e_z =
//! ω (I_xz, I_yz, I_zz), whose rate is ω̇ I_c e_z + ω² e_z × I_c e_z, and the z component of
//! e_z × (anything) is zero; the moment c × f of the body's force about an origin has the z
//! component c_x f_y − c_y f_x. So the joint torques see only m, the in-plane centre of mass
//! (c_x, c_y), I_zz and the in-plane components of the joint offsets and of gravity: offsets
//! along z, c_z, the products I_xz, I_yz (and I_xx, I_yy, I_xy) and gravity's z component change
//! only the forces along z and the moments about x and y, which the bearings carry. The same
//! holds for M(q): the kinetic energy ½ Σ (m |v_c|² + I_zz ω²) has only in-plane velocities.
//! The kernel reads none of them (`tests/planar_chain.rs` checks both statements).
//! Vectors are in the body frame B_i, at its origin (on joint i's axis): a motion
//! m = [ω; v_x; v_y] (ω about z, v the velocity of the origin point), a force f = [n; f_x; f_y]
//! (n the moment about the origin).
//!
//! - Joint i, of axis σ_i e_z (σ_i = ±1), turns B_i by θ_i = θ₀ᵢ + σ_i q_i from its parent P,
//!   whose origin is at r = (r_x, r_y) in P; with R = R(θ_i) and ρ = (−r_y, r_x) (so that
//!   ω × r = ω ρ and ρ · f = r × f), motions go to the child and forces to the parent as
//!   X m = [ω; Rᵀ(v + ω ρ)] and Xᵀ f = [n + ρ · R f; R f]. The motion subspace is S = [σ; 0; 0].
//!   θ_i enters through (sin q_i, cos q_i) of `data.sin_cos`, as the kinematics fill it.
//! - A body of mass m, centre of mass c = (c_x, c_y) and I_zz about it has, with h = m c and
//!   Î = I_zz + m |c|² about the origin, the inertia [[Î, −h_y, h_x], [−h_y, m, 0], [h_x, 0, m]].
//!   An articulated inertia keeps the general symmetric form [[a, bᵀ], [b, K]] (b a 2-vector,
//!   K 2 × 2), and goes to the parent as Xᵀ I X: a + 2 ρ · b' + ρᵀ K' ρ, b' + K' ρ, K', with
//!   b' = R b, K' = R K Rᵀ.
//! - Cross products, for m₁ = [ω₁; v₁], m₂ = [ω₂; v₂], m = [ω; v], f = [n; f]:
//!   m₁ ×ₘ m₂ = [0; v₁_y ω₂ − ω₁ v₂_y; ω₁ v₂_x − v₁_x ω₂] and
//!   m ×* f = [v_x f_y − v_y f_x; −ω f_y; ω f_x].
//!
//! Inverse dynamics: outward v_i = X v_λ + S q̇_i, a_i = X a_λ + S q̈_i + v_i ×ₘ S q̇_i from
//! a_0 = [0; −g_x; −g_y] (gravity as the base accelerating upward, its in-plane components in the
//! base frame), f_i = I_i a_i + v_i ×* I_i v_i; inward f_λ += Xᵀ f_i, τ_i = Sᵀ f_i + b_i q̇_i +
//! J_i q̈_i (viscous friction, rotor inertia).
//!
//! Mass matrix: composite inertias I^c_i = I_i + Xᵀ I^c_{i+1} X, which stay rigid-body inertias
//! (mass, first moment h, Î about the origin: h' = R h + m r, Î' = Î + 2 r · R h + m |r|²);
//! F = I^c_j S_j carried inward by Xᵀ gives M_ij = S_iᵀ F, and M_jj gains J_j.
//!
//! Forward dynamics: the articulated-body algorithm, as in [`super::articulated_body`] (its
//! module documentation gives the recursion) with these 3-vectors and 3 × 3 inertias.

use crate::model::{PlanarChain, PlanarJoint};
use crate::{Inertial, ModelError, Real, RobotData, RobotModel};

/// A planar motion [ω; v_x; v_y] or force [n; f_x; f_y].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Planar<T> {
    pub(crate) z: T,
    pub(crate) x: T,
    pub(crate) y: T,
}

impl<T: Real> Planar<T> {
    #[inline(always)]
    pub(crate) fn zero() -> Self {
        Self {
            z: T::zero(),
            x: T::zero(),
            y: T::zero(),
        }
    }

    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            z: self.z + o.z,
            x: self.x + o.x,
            y: self.y + o.y,
        }
    }

    /// self ×* f, self a motion and f a force.
    #[inline(always)]
    fn cross_force(&self, f: &Self) -> Self {
        Self {
            z: self.x * f.y - self.y * f.x,
            x: -(self.z * f.y),
            y: self.z * f.x,
        }
    }
}

/// The transform of one joint at its angle θ = θ₀ + σ q: (cos θ, sin θ) and the offset r.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PlanarTransform<T> {
    cos: T,
    sin: T,
    offset: [f64; 2],
}

impl<T: Real> PlanarTransform<T> {
    /// From the joint's (sin q, cos q).
    #[inline(always)]
    fn of(joint: &PlanarJoint, (s, c): (T, T)) -> Self {
        let s = if joint.sign < 0.0 { -s } else { s };
        let (cos, sin) = joint.joint_turn(c, s);
        Self {
            cos,
            sin,
            offset: joint.offset,
        }
    }

    /// R u for an in-plane u.
    #[inline(always)]
    fn turn(&self, x: T, y: T) -> (T, T) {
        (self.cos * x - self.sin * y, self.sin * x + self.cos * y)
    }

    /// Rᵀ u for an in-plane u.
    #[inline(always)]
    fn turn_back(&self, x: T, y: T) -> (T, T) {
        (self.cos * x + self.sin * y, self.cos * y - self.sin * x)
    }

    /// Rᵀ u for a constant in-plane u.
    #[inline(always)]
    fn turn_back_constant(&self, x: f64, y: f64) -> (T, T) {
        (self.cos * x + self.sin * y, self.cos * y - self.sin * x)
    }

    /// X m: a parent motion in the child frame (angular part unchanged).
    #[inline(always)]
    fn motion_to_child(&self, m: &Planar<T>) -> Planar<T> {
        let [rx, ry] = self.offset;
        let (x, y) = self.turn_back(m.x - m.z * ry, m.y + m.z * rx);
        Planar { z: m.z, x, y }
    }

    /// Xᵀ f: a child force in the parent frame, about the parent's origin.
    #[inline(always)]
    fn force_to_parent(&self, f: &Planar<T>) -> Planar<T> {
        let [rx, ry] = self.offset;
        let (x, y) = self.turn(f.x, f.y);
        Planar {
            z: f.z + y * rx - x * ry,
            x,
            y,
        }
    }
}

/// A rigid body's planar inertia about its frame's origin: mass m, first moment h = m c and
/// Î = I_zz + m |c|².
#[derive(Debug, Clone, Copy)]
struct RigidInertia<T> {
    mass: T,
    hx: T,
    hy: T,
    about_origin: T,
}

impl RigidInertia<f64> {
    #[inline(always)]
    fn of(body: &Inertial) -> Self {
        let (m, cx, cy) = (body.mass, body.com.x, body.com.y);
        Self {
            mass: m,
            hx: m * cx,
            hy: m * cy,
            about_origin: body.inertia[(2, 2)] + m * (cx * cx + cy * cy),
        }
    }

    /// I m, for a constant inertia.
    #[inline(always)]
    fn apply<T: Real>(&self, m: &Planar<T>) -> Planar<T> {
        Planar {
            z: m.z * self.about_origin - m.x * self.hy + m.y * self.hx,
            x: m.x * self.mass - m.z * self.hy,
            y: m.y * self.mass + m.z * self.hx,
        }
    }
}

impl<T: Real> RigidInertia<T> {
    #[inline(always)]
    fn lift(c: &RigidInertia<f64>) -> Self {
        Self {
            mass: T::cst(c.mass),
            hx: T::cst(c.hx),
            hy: T::cst(c.hy),
            about_origin: T::cst(c.about_origin),
        }
    }

    /// Xᵀ I X: the inertia about the parent's origin, in its frame (see the module
    /// documentation).
    #[inline(always)]
    fn in_parent(&self, x: &PlanarTransform<T>) -> Self {
        let [rx, ry] = x.offset;
        let (hx, hy) = x.turn(self.hx, self.hy);
        let r2 = rx * rx + ry * ry;
        Self {
            mass: self.mass,
            hx: hx + self.mass * rx,
            hy: hy + self.mass * ry,
            about_origin: self.about_origin + (hx * rx + hy * ry) * 2.0 + self.mass * r2,
        }
    }

    #[inline(always)]
    fn add(&self, o: &Self) -> Self {
        Self {
            mass: self.mass + o.mass,
            hx: self.hx + o.hx,
            hy: self.hy + o.hy,
            about_origin: self.about_origin + o.about_origin,
        }
    }
}

/// A general symmetric planar inertia [[a, bᵀ], [b, K]] (an articulated inertia).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PlanarInertia<T> {
    a: T,
    bx: T,
    by: T,
    kxx: T,
    kxy: T,
    kyy: T,
}

impl<T: Real> PlanarInertia<T> {
    #[inline(always)]
    fn zero() -> Self {
        Self {
            a: T::zero(),
            bx: T::zero(),
            by: T::zero(),
            kxx: T::zero(),
            kxy: T::zero(),
            kyy: T::zero(),
        }
    }

    #[inline(always)]
    fn rigid(body: &RigidInertia<f64>) -> Self {
        Self {
            a: T::cst(body.about_origin),
            bx: T::cst(-body.hy),
            by: T::cst(body.hx),
            kxx: T::cst(body.mass),
            kxy: T::zero(),
            kyy: T::cst(body.mass),
        }
    }

    /// I m.
    #[inline(always)]
    fn apply(&self, m: &Planar<T>) -> Planar<T> {
        Planar {
            z: self.a * m.z + self.bx * m.x + self.by * m.y,
            x: self.bx * m.z + self.kxx * m.x + self.kxy * m.y,
            y: self.by * m.z + self.kxy * m.x + self.kyy * m.y,
        }
    }

    /// Xᵀ I X (see the module documentation). R K Rᵀ by the double angle: the mean of K's
    /// diagonal stays, its deviator [[d, e], [e, −d]] turns by 2θ.
    #[inline(always)]
    fn in_parent(&self, x: &PlanarTransform<T>) -> Self {
        let [rx, ry] = x.offset;
        let (bx, by) = x.turn(self.bx, self.by);
        let (c, s) = (x.cos, x.sin);
        let (c2, s2) = (c * c - s * s, (c * s) * 2.0);
        let mean = (self.kxx + self.kyy) * 0.5;
        let (d, e) = ((self.kxx - self.kyy) * 0.5, self.kxy);
        let (d, e) = (d * c2 - e * s2, d * s2 + e * c2);
        let (kxx, kxy, kyy) = (mean + d, e, mean - d);
        // ρ = (−r_y, r_x); K' ρ and ρᵀ K' ρ.
        let k_rho_x = kxy * rx - kxx * ry;
        let k_rho_y = kyy * rx - kxy * ry;
        let b_rho = by * rx - bx * ry;
        let rho_k_rho = k_rho_y * rx - k_rho_x * ry;
        Self {
            a: self.a + b_rho * 2.0 + rho_k_rho,
            bx: bx + k_rho_x,
            by: by + k_rho_y,
            kxx,
            kxy,
            kyy,
        }
    }

    #[inline(always)]
    fn add_assign(&mut self, o: &Self) {
        self.a += o.a;
        self.bx += o.bx;
        self.by += o.by;
        self.kxx += o.kxx;
        self.kxy += o.kxy;
        self.kyy += o.kyy;
    }
}

/// The per-body quantities of the planar recursions, in the body's frame.
#[derive(Debug, Clone, Copy)]
pub struct PlanarBody<T: Real> {
    transform: PlanarTransform<T>,
    /// Newton–Euler: the body's force, then with its outboard bodies'.
    force: Planar<T>,
    /// Articulated-body: velocity-product acceleration c, inertia I^A, bias p^A, U / σ, 1 / D, u.
    bias_acceleration: Planar<T>,
    inertia: PlanarInertia<T>,
    bias_force: Planar<T>,
    u_column: Planar<T>,
    inv_d: T,
    u: T,
}

impl<T: Real> PlanarBody<T> {
    pub(crate) fn zero() -> Self {
        Self {
            transform: PlanarTransform {
                cos: T::one(),
                sin: T::zero(),
                offset: [0.0; 2],
            },
            force: Planar::zero(),
            bias_acceleration: Planar::zero(),
            inertia: PlanarInertia::zero(),
            bias_force: Planar::zero(),
            u_column: Planar::zero(),
            inv_d: T::zero(),
            u: T::zero(),
        }
    }
}

/// σ x for σ = ±1.
#[inline(always)]
fn signed<T: Real>(sign: f64, x: T) -> T {
    if sign < 0.0 {
        -x
    } else {
        x
    }
}

/// The base's acceleration [0; −g_x; −g_y] (gravity's in-plane components in the base frame), or
/// zero.
#[inline(always)]
fn base_acceleration<T: Real>(model: &RobotModel, with_gravity: bool) -> Planar<T> {
    if with_gravity {
        Planar {
            z: T::zero(),
            x: T::cst(-model.gravity.x),
            y: T::cst(-model.gravity.y),
        }
    } else {
        Planar::zero()
    }
}

/// The joints' transforms from `data.sin_cos` into the bodies' scratch.
#[inline(always)]
fn transforms<T: Real>(chain: &PlanarChain, data: &mut RobotData<T>) {
    for (i, joint) in chain.joints.iter().enumerate() {
        data.planar[i].transform = PlanarTransform::of(joint, data.sin_cos[i]);
    }
}

/// Inverse dynamics τ = M(q) a + C(q, v) v + B v + G(q) into `data.tau` (gravity only if
/// `with_gravity`; `a` = None for zero accelerations), at the joints' (sin q, cos q) of
/// `data.sin_cos`.
pub(crate) fn inverse_dynamics<T: Real>(
    model: &RobotModel,
    chain: &PlanarChain,
    data: &mut RobotData<T>,
    v: &[T],
    a: Option<&[T]>,
    with_gravity: bool,
) {
    transforms(chain, data);
    inverse_dynamics_at_transforms(model, chain, data, v, a, with_gravity);
}

/// The mass matrix M(q) into `data.mass_matrix` and the bias C(q, v) v + B v + G(q) into
/// `data.tau`, at the joints' (sin q, cos q) of `data.sin_cos`: [`mass_matrix`] and
/// [`inverse_dynamics`] at zero acceleration with gravity, the joints' transforms formed once for
/// both (the same operations, so the same results).
pub(crate) fn mass_matrix_and_bias<T: Real>(
    model: &RobotModel,
    chain: &PlanarChain,
    data: &mut RobotData<T>,
    v: &[T],
) {
    transforms(chain, data);
    mass_matrix_at_transforms(model, chain, data);
    inverse_dynamics_at_transforms(model, chain, data, v, None, true);
}

/// [`inverse_dynamics`] with the joints' transforms already in the bodies' scratch.
#[inline(always)]
fn inverse_dynamics_at_transforms<T: Real>(
    model: &RobotModel,
    chain: &PlanarChain,
    data: &mut RobotData<T>,
    v: &[T],
    a: Option<&[T]>,
    with_gravity: bool,
) {
    let (mut vel_p, mut acc_p) = (Planar::zero(), base_acceleration(model, with_gravity));
    for (i, (joint, planar)) in model.joints.iter().zip(&chain.joints).enumerate() {
        let body = &mut data.planar[i];
        let x = &body.transform;
        let rate = signed(planar.sign, v[i]);
        let mut vel = x.motion_to_child(&vel_p);
        let mut acc = x.motion_to_child(&acc_p);
        vel.z += rate;
        // v ×ₘ S q̇ = [0; v_y σ q̇; −v_x σ q̇].
        acc.x += vel.y * rate;
        acc.y -= vel.x * rate;
        if let Some(a) = a {
            acc.z += signed(planar.sign, a[i]);
        }
        let inertia = RigidInertia::of(&joint.body);
        body.force = inertia
            .apply(&acc)
            .add(vel.cross_force(&inertia.apply(&vel)));
        vel_p = vel;
        acc_p = acc;
    }
    for i in (0..chain.joints.len()).rev() {
        let (joint, planar) = (&model.joints[i], &chain.joints[i]);
        let body = &data.planar[i];
        let f = body.force;
        let mut tau = signed(planar.sign, f.z) + v[i] * joint.damping;
        if let Some(a) = a {
            tau += a[i] * joint.armature;
        }
        data.tau[i] = tau;
        if i > 0 {
            let f_parent = body.transform.force_to_parent(&f);
            let parent = &mut data.planar[i - 1].force;
            *parent = parent.add(f_parent);
        }
    }
}

/// [`inverse_dynamics`] at accelerations `a` (n) held constant, for the dual-number passes that
/// differentiate along q and q̇ only: the same operations on every part that is read and not an
/// exact zero, so the same torques (up to the sign of a zero).
///
/// What it leaves out: the derivative parts of q̈ (zero: `a` is `f64`); for the first body, the
/// parent's motion, which is the base's: its velocity is zero, so X v_λ = 0 and
/// v_1 = S q̇_1 = [σ q̇_1; 0; 0] (then v_1 ×ₘ S q̇_1 = 0), and its acceleration [0; −g] has no
/// derivative parts; and the first body's own force along x and y, which nothing reads
/// (τ_1 = σ n_1 + b_1 q̇_1 + J_1 q̈_1, and the base takes no torque): for v_1 = [ω; 0; 0] the
/// velocity product v_1 ×* I v_1 = [0; −ω (h_x ω); −ω (h_y ω)] has no n, and of I a_1 only n
/// is kept. `data.planar[0].force` thus holds the moment n_1 with the outboard bodies' about the
/// first joint, and zero along x and y.
pub(crate) fn inverse_dynamics_at_constant_acceleration<T: Real>(
    model: &RobotModel,
    chain: &PlanarChain,
    data: &mut RobotData<T>,
    v: &[T],
    a: &[f64],
    with_gravity: bool,
) {
    transforms(chain, data);
    // Every buffer cut to n, so that the loops index without bounds checks.
    let n = chain.joints.len();
    let (joints, planar, v, a) = (&model.joints[..n], &chain.joints[..n], &v[..n], &a[..n]);
    let (bodies, tau) = (&mut data.planar[..n], &mut data.tau.as_mut_slice()[..n]);
    let base: Planar<f64> = base_acceleration(model, with_gravity);
    let (mut vel_p, mut acc_p) = (Planar::<T>::zero(), Planar::<T>::zero());
    for i in 0..n {
        let body = &mut bodies[i];
        let x = &body.transform;
        let sign = planar[i].sign;
        let rate = signed(sign, v[i]);
        let inertia = RigidInertia::of(&joints[i].body);
        let (vel, acc, velocity_product) = if i == 0 {
            let [rx, ry] = x.offset;
            let (ax, ay) = x.turn_back_constant(base.x - base.z * ry, base.y + base.z * rx);
            let acc = Planar {
                z: T::cst(base.z + signed(sign, a[i])),
                x: ax,
                y: ay,
            };
            let vel = Planar {
                z: rate,
                x: T::zero(),
                y: T::zero(),
            };
            (vel, acc, Planar::zero())
        } else {
            let mut vel = x.motion_to_child(&vel_p);
            let mut acc = x.motion_to_child(&acc_p);
            vel.z += rate;
            // v ×ₘ S q̇ = [0; v_y σ q̇; −v_x σ q̇].
            acc.x += vel.y * rate;
            acc.y -= vel.x * rate;
            acc.z = acc.z + signed(sign, a[i]);
            (vel, acc, vel.cross_force(&inertia.apply(&vel)))
        };
        let force = inertia.apply(&acc);
        body.force = if i == 0 {
            Planar {
                z: force.z,
                ..Planar::zero()
            }
        } else {
            force.add(velocity_product)
        };
        vel_p = vel;
        acc_p = acc;
    }
    for i in (0..n).rev() {
        let f = bodies[i].force;
        tau[i] = signed(planar[i].sign, f.z) + v[i] * joints[i].damping + a[i] * joints[i].armature;
        if i > 1 {
            let f_parent = bodies[i].transform.force_to_parent(&f);
            let parent = &mut bodies[i - 1].force;
            *parent = parent.add(f_parent);
        } else if i == 1 {
            bodies[0].force.z += bodies[1].transform.force_to_parent(&f).z;
        }
    }
}

/// The mass matrix M(q) (rotor inertia on the diagonal) into `data.mass_matrix`, by the
/// composite-rigid-body algorithm, at the joints' (sin q, cos q) of `data.sin_cos`.
pub(crate) fn mass_matrix<T: Real>(
    model: &RobotModel,
    chain: &PlanarChain,
    data: &mut RobotData<T>,
) {
    transforms(chain, data);
    mass_matrix_at_transforms(model, chain, data);
}

/// [`mass_matrix`] with the joints' transforms already in the bodies' scratch.
#[inline(always)]
fn mass_matrix_at_transforms<T: Real>(
    model: &RobotModel,
    chain: &PlanarChain,
    data: &mut RobotData<T>,
) {
    let n = chain.joints.len();
    let mut composite = RigidInertia::<T>::lift(&RigidInertia::of(&model.joints[n - 1].body));
    for j in (0..n).rev() {
        if j + 1 < n {
            let outboard = composite.in_parent(&data.planar[j + 1].transform);
            composite = RigidInertia::lift(&RigidInertia::of(&model.joints[j].body)).add(&outboard);
        }
        // F = I^c_j S_j / σ_j, carried inward; M_ij = σ_i σ_j F_n.
        let sign_j = chain.joints[j].sign;
        let mut f = Planar {
            z: composite.about_origin,
            x: -composite.hy,
            y: composite.hx,
        };
        data.mass_matrix[(j, j)] = f.z + model.joints[j].armature;
        for i in (0..j).rev() {
            f = data.planar[i + 1].transform.force_to_parent(&f);
            let m_ij = signed(sign_j * chain.joints[i].sign, f.z);
            data.mass_matrix[(i, j)] = m_ij;
            data.mass_matrix[(j, i)] = m_ij;
        }
    }
}

mod constants;
mod fixed_size;
mod fixed_size_inverse_dynamics;
mod fixed_size_mass_matrix;
pub use fixed_size::PlanarArticulatedBody;
pub(crate) use fixed_size_inverse_dynamics::PlanarInverseDynamics;
pub use fixed_size_mass_matrix::PlanarMassMatrixAndBias;

/// Forward dynamics q̈ = M⁻¹ (τ − C v − B v − G) into `data.qdd` by the articulated-body
/// algorithm, from q directly: writes `data.sin_cos`; M, its factor and `data.tau` are left
/// alone. Fails, naming the joint, where the articulated inertia about a joint axis is not
/// positive.
pub(crate) fn articulated_body_forward_dynamics<T: Real>(
    model: &RobotModel,
    chain: &PlanarChain,
    data: &mut RobotData<T>,
    q: &[T],
    v: &[T],
    tau: &[T],
) -> Result<(), ModelError> {
    let n = chain.joints.len();
    // Outward: velocities, velocity products, rigid inertias and bias forces.
    let mut vel_p = Planar::zero();
    for (i, (joint, planar)) in model.joints.iter().zip(&chain.joints).enumerate() {
        data.sin_cos[i] = q[i].sin_cos();
        let body = &mut data.planar[i];
        body.transform = PlanarTransform::of(planar, data.sin_cos[i]);
        let rate = signed(planar.sign, v[i]);
        let mut vel = body.transform.motion_to_child(&vel_p);
        vel.z += rate;
        body.bias_acceleration = Planar {
            z: T::zero(),
            x: vel.y * rate,
            y: -(vel.x * rate),
        };
        let rigid = RigidInertia::of(&joint.body);
        body.inertia = PlanarInertia::rigid(&rigid);
        body.bias_force = vel.cross_force(&rigid.apply(&vel));
        vel_p = vel;
    }
    // Inward: articulated inertias and bias forces, folded into each parent.
    for i in (0..n).rev() {
        let (joint, planar) = (&model.joints[i], &chain.joints[i]);
        let body = &mut data.planar[i];
        let ia = body.inertia;
        // U = I^A S = σ [a; b]; D = Sᵀ U + J = a + J (σ² = 1); u = τ − b q̇ − Sᵀ p^A.
        let column = Planar {
            z: ia.a,
            x: ia.bx,
            y: ia.by,
        };
        let d = ia.a + joint.armature;
        if !(d.value() > 0.0) {
            return Err(ModelError::NotPositiveDefinite {
                index: i,
                pivot: d.value(),
            });
        }
        let inv_d = d.recip();
        let u = tau[i] - v[i] * joint.damping - signed(planar.sign, body.bias_force.z);
        body.u_column = column;
        body.inv_d = inv_d;
        body.u = u;
        if i == 0 {
            break;
        }
        // I^a = I^A − U Uᵀ / D (U Uᵀ = column columnᵀ), p^a = p^A + I^a c + U u / D.
        let scaled = Planar {
            z: column.z * inv_d,
            x: column.x * inv_d,
            y: column.y * inv_d,
        };
        let reduced = PlanarInertia {
            a: ia.a - column.z * scaled.z,
            bx: ia.bx - column.x * scaled.z,
            by: ia.by - column.y * scaled.z,
            kxx: ia.kxx - column.x * scaled.x,
            kxy: ia.kxy - column.x * scaled.y,
            kyy: ia.kyy - column.y * scaled.y,
        };
        let su = signed(planar.sign, u);
        let pa = body
            .bias_force
            .add(reduced.apply(&body.bias_acceleration))
            .add(Planar {
                z: scaled.z * su,
                x: scaled.x * su,
                y: scaled.y * su,
            });
        let x = body.transform;
        let inertia_p = reduced.in_parent(&x);
        let force_p = x.force_to_parent(&pa);
        let parent = &mut data.planar[i - 1];
        parent.inertia.add_assign(&inertia_p);
        parent.bias_force = parent.bias_force.add(force_p);
    }
    // Outward: accelerations from the base's [0; −g].
    let mut acc_p = base_acceleration(model, true);
    for (i, planar) in chain.joints.iter().enumerate() {
        let body = &data.planar[i];
        let acc = body
            .transform
            .motion_to_child(&acc_p)
            .add(body.bias_acceleration);
        let u_dot_a = body.u_column.z * acc.z + body.u_column.x * acc.x + body.u_column.y * acc.y;
        let qdd = (body.u - signed(planar.sign, u_dot_a)) * body.inv_d;
        data.qdd[i] = qdd;
        acc_p = Planar {
            z: acc.z + signed(planar.sign, qdd),
            ..acc
        };
    }
    Ok(())
}
