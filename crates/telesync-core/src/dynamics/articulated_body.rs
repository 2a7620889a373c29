//! Forward dynamics q̈ = M⁻¹ (τ − C q̇ − B q̇ − G) by the articulated-body algorithm
//! (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, § 7.3), in body frames, in O(n).
//!
//! It gives the same q̈ as [`super::forward_dynamics`] (mass matrix, bias, Cholesky solve) without
//! forming M; the simulated plant, which needs q̈ only, calls it. A planar chain runs the planar
//! kernel's articulated-body algorithm instead ([`super::planar_chain`]).
//!
//! Spatial vectors are angular first, expressed in the body frame B_i at its origin: a motion
//! v = [ω; v_O] (v_O the velocity of the origin point), a force f = [n; f] (n the moment about the
//! origin). A body of mass m, centre of mass c and inertia I_c about it has the spatial inertia
//! [[I_c − m \[c\]×², m \[c\]×], [−m \[c\]×, m 1]]; an articulated inertia keeps the general form
//! [[A, B], [Bᵀ, M]] (A, M symmetric). The motion subspace of a revolute joint about the unit
//! axis a is S = [a; 0], of a prismatic joint S = [0; a]. With E = R_PBᵀ and r the origin of B_i
//! in its parent frame P:
//!
//! - outward: v_i = X_i v_λ + S q̇_i, c_i = v_i ×ₘ S q̇_i, p_i = v_i ×* (I_i v_i), I^A_i = I_i;
//! - inward: U = I^A S, D = Sᵀ U + armature, u = τ − b q̇ − Sᵀ p^A;
//!   I^a = I^A − U Uᵀ / D, p^a = p^A + I^a c + U u / D, and the parent gains X_iᵀ I^a X_i and
//!   X_iᵀ p^a, where, with R = R_PB, the inertia turns to R A Rᵀ, R B Rᵀ, R M Rᵀ and moves to P's
//!   origin as A − B \[r\]× + \[r\]× Bᵀ − \[r\]× M \[r\]×, B + \[r\]× M, M;
//! - outward: a' = X_i a_λ + c_i, q̈_i = (u − Uᵀ a') / D, a_i = a' + S q̈_i, from the base's
//!   a_0 = [0; −g] (gravity as the base accelerating upward).
//!
//! The joint rotations are those of the body-frame Newton–Euler recursion
//! ([`super::newton_euler`]): about ±x, ±y, ±z a vector turns in four products.

use nalgebra::{Matrix3, Vector3};

use super::newton_euler::JointFrame;
use crate::kinematics::{cross, dot, lift_vec, mat_vec};
use crate::{Joint, JointKind, ModelError, Real, RobotData, RobotModel};

/// The articulated-body algorithm's quantities of one body, in its own frame (see the module
/// documentation).
#[derive(Debug, Clone, Copy)]
pub struct ArticulatedBody<T: Real> {
    /// Spatial velocity [ω; v_O].
    omega: Vector3<T>,
    velocity: Vector3<T>,
    /// Velocity-product acceleration c = v ×ₘ S q̇.
    bias_angular: Vector3<T>,
    bias_linear: Vector3<T>,
    /// Articulated inertia [[A, B], [Bᵀ, M]].
    a: Matrix3<T>,
    b: Matrix3<T>,
    m: Matrix3<T>,
    /// Articulated bias force p^A = [n; f].
    moment: Vector3<T>,
    force: Vector3<T>,
    /// U = I^A S, 1 / D and u.
    u_angular: Vector3<T>,
    u_linear: Vector3<T>,
    inv_d: T,
    u: T,
}

impl<T: Real> ArticulatedBody<T> {
    pub(crate) fn zero() -> Self {
        let z = Vector3::from_element(T::zero());
        let zz = Matrix3::from_element(T::zero());
        Self {
            omega: z,
            velocity: z,
            bias_angular: z,
            bias_linear: z,
            a: zz,
            b: zz,
            m: zz,
            moment: z,
            force: z,
            u_angular: z,
            u_linear: z,
            inv_d: T::zero(),
            u: T::zero(),
        }
    }
}

/// [c]× for a constant c, times m.
#[inline(always)]
fn skew_scaled<T: Real>(c: &Vector3<f64>, m: f64) -> Matrix3<T> {
    let (x, y, z) = (c.x * m, c.y * m, c.z * m);
    Matrix3::new(
        T::zero(),
        T::cst(-z),
        T::cst(y),
        T::cst(z),
        T::zero(),
        T::cst(-x),
        T::cst(-y),
        T::cst(x),
        T::zero(),
    )
}

/// [r]× Y for a 3 × 3 Y: each column of Y crossed with r.
#[inline(always)]
fn cross_columns<T: Real>(r: &Vector3<T>, y: &Matrix3<T>) -> Matrix3<T> {
    let mut out = *y;
    for c in 0..3 {
        let col = cross(r, &Vector3::new(y[(0, c)], y[(1, c)], y[(2, c)]));
        out[(0, c)] = col.x;
        out[(1, c)] = col.y;
        out[(2, c)] = col.z;
    }
    out
}

/// R Y Rᵀ for R = R_PB of `frame` (each column of Y turned, then each row).
#[inline(always)]
fn to_parent<T: Real>(frame: &JointFrame<'_>, y: &Matrix3<T>, s: T, c: T) -> Matrix3<T> {
    let mut ry = *y;
    for col in 0..3 {
        let v = frame.in_parent(&Vector3::new(y[(0, col)], y[(1, col)], y[(2, col)]), s, c);
        ry[(0, col)] = v.x;
        ry[(1, col)] = v.y;
        ry[(2, col)] = v.z;
    }
    // (R (R Y)ᵀ)ᵀ = R Y Rᵀ: turn the rows of R Y.
    let mut out = ry;
    for row in 0..3 {
        let v = frame.in_parent(
            &Vector3::new(ry[(row, 0)], ry[(row, 1)], ry[(row, 2)]),
            s,
            c,
        );
        out[(row, 0)] = v.x;
        out[(row, 1)] = v.y;
        out[(row, 2)] = v.z;
    }
    out
}

/// Forward dynamics q̈ = M⁻¹ (τ − C v − B v − G) into `data.qdd`, by the articulated-body
/// algorithm (q, v, τ: n each); in planar spatial algebra for a planar chain
/// ([`super::planar_chain`]).
///
/// Writes `data.sin_cos` and the algorithm's buffers; M, its factor and `data.tau` are left
/// alone. Fails, naming the joint, where the articulated inertia along a joint axis is not
/// positive (M singular).
pub fn articulated_body_forward_dynamics<T: Real>(
    model: &RobotModel,
    data: &mut RobotData<T>,
    q: &[T],
    v: &[T],
    tau: &[T],
) -> Result<(), ModelError> {
    let n = model.dof();
    assert!(
        q.len() == n && v.len() == n && tau.len() == n,
        "q, v and τ of {n} joints"
    );
    if let Some(chain) = model.planar_chain() {
        return super::planar_chain::articulated_body_forward_dynamics(
            model, chain, data, q, v, tau,
        );
    }
    outward_velocities(model, data, q, v);
    let drive = |i: usize| tau[i] - v[i] * model.joints[i].damping;
    inward_articulated_inertias(model, data, q, drive)?;
    outward_accelerations(model, data, q);
    Ok(())
}

/// Outward: each body's velocity, velocity-product acceleration c_i, rigid inertia I^A_i = I_i
/// and bias force p_i; writes `data.sin_cos`.
fn outward_velocities<T: Real>(model: &RobotModel, data: &mut RobotData<T>, q: &[T], v: &[T]) {
    let zero = Vector3::from_element(T::zero());
    let (mut w_p, mut v_p) = (zero, zero);
    for (i, joint) in model.joints.iter().enumerate() {
        let frame = JointFrame::of(joint);
        let (s, c) = if joint.is_revolute() {
            q[i].sin_cos()
        } else {
            (T::zero(), T::one())
        };
        data.sin_cos[i] = (s, c);
        let r = origin_in_parent(&frame, q[i]);
        let w_in = frame.in_child(&w_p, s, c);
        let v_in = frame.in_child(&(v_p + cross(&w_p, &r)), s, c);
        let axis = lift_vec::<T>(&frame.axis);
        let sv = axis * v[i];
        let body = &mut data.articulated[i];
        let (w, vel) = match joint.kind {
            JointKind::Revolute { .. } => {
                let w = w_in + sv;
                body.bias_angular = cross(&w, &sv);
                body.bias_linear = cross(&v_in, &sv);
                (w, v_in)
            }
            JointKind::Prismatic => {
                body.bias_angular = zero;
                body.bias_linear = cross(&w_in, &sv);
                (w_in, v_in + sv)
            }
        };
        body.omega = w;
        body.velocity = vel;
        let inertial = &joint.body;
        let mc = skew_scaled::<T>(&inertial.com, inertial.mass);
        let cc = cross_columns(&lift_vec::<T>(&inertial.com), &mc);
        body.a = inertial.inertia.map(T::cst) - cc;
        body.b = mc;
        body.m = Matrix3::from_diagonal_element(T::cst(inertial.mass));
        // h = I v, p = v ×* h = [ω × h_n + v × h_f; ω × h_f].
        let h_n = mat_vec(&body.a, &w) + mat_vec(&body.b, &vel);
        let h_f = vel * T::cst(inertial.mass) - mat_vec(&body.b, &w);
        body.moment = cross(&w, &h_n) + cross(&vel, &h_f);
        body.force = cross(&w, &h_f);
        w_p = w;
        v_p = vel;
    }
}

/// Inward: U, D and u of each joint, and the articulated inertia and bias force I^a, p^a folded
/// into the parent. Fails, naming the joint, where D is not positive.
///
/// `drive(i)` is the joint's effort less its viscous friction, τ_i − b_i q̇_i.
fn inward_articulated_inertias<T: Real>(
    model: &RobotModel,
    data: &mut RobotData<T>,
    q: &[T],
    drive: impl Fn(usize) -> T,
) -> Result<(), ModelError> {
    for i in (0..model.dof()).rev() {
        let joint = &model.joints[i];
        let axis = lift_vec::<T>(&joint.axis);
        let body = &mut data.articulated[i];
        let (u_ang, u_lin, s_p) = match joint.kind {
            JointKind::Revolute { .. } => (
                mat_vec(&body.a, &axis),
                mat_vec(&body.b.transpose(), &axis),
                dot(&axis, &body.moment),
            ),
            JointKind::Prismatic => (
                mat_vec(&body.b, &axis),
                mat_vec(&body.m, &axis),
                dot(&axis, &body.force),
            ),
        };
        let d = match joint.kind {
            JointKind::Revolute { .. } => dot(&axis, &u_ang),
            JointKind::Prismatic => dot(&axis, &u_lin),
        } + joint.armature;
        if !(d.value() > 0.0) {
            return Err(ModelError::NotPositiveDefinite {
                index: i,
                pivot: d.value(),
            });
        }
        let inv_d = d.recip();
        let u = drive(i) - s_p;
        body.u_angular = u_ang;
        body.u_linear = u_lin;
        body.inv_d = inv_d;
        body.u = u;
        if i == 0 {
            break;
        }
        fold_into_parent(joint, data, i, q[i]);
    }
    Ok(())
}

/// Folds body i's articulated inertia and bias force, I^a = I^A − U Uᵀ / D and
/// p^a = p^A + I^a c + U u / D, into its parent's, turned into and moved to the parent's frame.
fn fold_into_parent<T: Real>(joint: &Joint, data: &mut RobotData<T>, i: usize, q_i: T) {
    // I^a = I^A − U Uᵀ / D, p^a = p^A + I^a c + U u / D.
    let body = &data.articulated[i];
    let (u_ang, u_lin, inv_d, u) = (body.u_angular, body.u_linear, body.inv_d, body.u);
    let outer = |x: &Vector3<T>, y: &Vector3<T>| Matrix3::from_fn(|r, k| x[r] * y[k] * inv_d);
    let ia_a = body.a - outer(&u_ang, &u_ang);
    let ia_b = body.b - outer(&u_ang, &u_lin);
    let ia_m = body.m - outer(&u_lin, &u_lin);
    let (ca, cl) = (body.bias_angular, body.bias_linear);
    let ud = u * inv_d;
    let pa_n = body.moment + mat_vec(&ia_a, &ca) + mat_vec(&ia_b, &cl) + u_ang * ud;
    let pa_f = body.force + mat_vec(&ia_b.transpose(), &ca) + mat_vec(&ia_m, &cl) + u_lin * ud;
    // To the parent: turn, then move the reference point to the parent's origin.
    let frame = JointFrame::of(joint);
    let (s, c) = data.sin_cos[i];
    let r = origin_in_parent(&frame, q_i);
    let a_p = to_parent(&frame, &ia_a, s, c);
    let b_p = to_parent(&frame, &ia_b, s, c);
    let m_p = to_parent(&frame, &ia_m, s, c);
    let f_p = frame.in_parent(&pa_f, s, c);
    let n_p = frame.in_parent(&pa_n, s, c) + cross(&r, &f_p);
    let rb_t = cross_columns(&r, &b_p.transpose());
    let rm = cross_columns(&r, &m_p);
    let rmr = cross_columns(&r, &rm.transpose());
    let parent = &mut data.articulated[i - 1];
    // −B [r]× = ([r]× Bᵀ)ᵀ; [r]× M [r]× = −[r]× ([r]× M)ᵀ.
    parent.a += a_p + rb_t.transpose() + rb_t + rmr;
    parent.b += b_p + rm;
    parent.m += m_p;
    parent.moment += n_p;
    parent.force += f_p;
}

/// Outward: q̈_i = (u − Uᵀ a') / D into `data.qdd`, from the base's a_0 = [0; −g].
fn outward_accelerations<T: Real>(model: &RobotModel, data: &mut RobotData<T>, q: &[T]) {
    let zero = Vector3::from_element(T::zero());
    let (mut wd_p, mut a_p) = (zero, -lift_vec::<T>(&model.gravity));
    for (i, joint) in model.joints.iter().enumerate() {
        let frame = JointFrame::of(joint);
        let (s, c) = data.sin_cos[i];
        let r = origin_in_parent(&frame, q[i]);
        let body = &data.articulated[i];
        let wd = frame.in_child(&wd_p, s, c) + body.bias_angular;
        let acc = frame.in_child(&(a_p + cross(&wd_p, &r)), s, c) + body.bias_linear;
        let qdd = (body.u - dot(&body.u_angular, &wd) - dot(&body.u_linear, &acc)) * body.inv_d;
        data.qdd[i] = qdd;
        let axis = lift_vec::<T>(&frame.axis);
        match joint.kind {
            JointKind::Revolute { .. } => {
                wd_p = wd + axis * qdd;
                a_p = acc;
            }
            JointKind::Prismatic => {
                wd_p = wd;
                a_p = acc + axis * qdd;
            }
        }
    }
}

/// Origin of the joint's child frame in its parent frame (m): constant for a revolute joint,
/// moved along the axis by the slide `q` for a prismatic one.
#[inline(always)]
fn origin_in_parent<T: Real>(frame: &JointFrame<'_>, q: T) -> Vector3<T> {
    match frame.joint.kind {
        JointKind::Revolute { .. } => lift_vec(&frame.joint.origin_translation),
        JointKind::Prismatic => frame.origin(q),
    }
}
