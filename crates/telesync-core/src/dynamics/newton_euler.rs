//! Inverse dynamics by the recursive Newton–Euler algorithm, in body frames:
//! τ = M(q) q̈ + C(q, q̇) q̇ + B q̇ + G(q).
//!
//! Every body's velocities, accelerations and forces are expressed in its own frame B_i, where
//! its centre of mass c_i and inertia I_i are constant and its joint turns it about a constant
//! axis a_i: R_{P,B}(q) = R_origin R(a_i, q_i), so q enters only through sin q_i and cos q_i,
//! which the kinematics already hold. Outward, with r_i the origin of B_i in its parent frame:
//!
//! ω_i = Rᵀ ω_{i−1} + a_i q̇_i,  ω̇_i = Rᵀ ω̇_{i−1} + a_i q̈_i + (Rᵀ ω_{i−1}) × a_i q̇_i,
//! a_i = Rᵀ (a_{i−1} + ω̇_{i−1} × r_i + ω_{i−1} × (ω_{i−1} × r_i)),
//! f_i = m_i (a_i + ω̇_i × c_i + ω_i × (ω_i × c_i)),  n_i = I_i ω̇_i + ω_i × I_i ω_i + c_i × f_i,
//!
//! (a prismatic joint adds a_i q̈_i + 2 ω × a_i q̇_i to the acceleration instead), and inward
//! f_i += R f_{i+1}, n_i += R n_{i+1} + r_{i+1} × R f_{i+1}, τ_i = a_iᵀ n_i (or a_iᵀ f_i) plus
//! friction and rotor inertia. Gravity enters as the base accelerating upward at −g.
//!
//! A joint about a coordinate axis (±x, ±y, ±z, the common case) turns a vector in four products,
//! and an identity origin rotation is skipped: with dual numbers these rotations are most of the
//! recursion's cost.

use nalgebra::{Matrix3, Vector3};

use super::planar_chain;
use crate::kinematics::{const_mat_vec, cross, forward_kinematics, lift_vec};
use crate::{Joint, JointKind, Real, RobotData, RobotModel};

/// Longest chain the zero-acceleration buffers on the stack hold.
pub(crate) const MAX_STACK_DOF: usize = RobotModel::MAX_DOF;

/// Inverse dynamics τ = M(q) a + C(q, v) v + B v + G(q) into `data.tau`.
pub fn inverse_dynamics<T: Real>(
    model: &RobotModel,
    data: &mut RobotData<T>,
    q: &[T],
    v: &[T],
    a: &[T],
) {
    forward_kinematics(model, data, q);
    rnea_from_kinematics(model, data, q, v, a, true);
}

/// The joint positions the body-frame recursion reads at the last kinematics: the slide of each
/// prismatic joint, z_iᵀ (p_i − p_joint,i); revolute joints are read through `data.sin_cos`.
fn slides_at_kinematics<T: Real>(
    model: &RobotModel,
    data: &RobotData<T>,
    out: &mut [T; MAX_STACK_DOF],
) {
    for (i, joint) in model.joints.iter().enumerate() {
        out[i] = match joint.kind {
            JointKind::Revolute { .. } => T::zero(),
            JointKind::Prismatic => {
                let d = data.position[i] - data.link_start[i];
                let z = data.axis[i];
                d.x * z.x + d.y * z.y + d.z * z.z
            }
        };
    }
}

/// Inverse dynamics at zero acceleration from the last kinematics, velocities `v`.
fn zero_acceleration<T: Real>(model: &RobotModel, data: &mut RobotData<T>, v: Option<&[T]>) {
    let n = model.dof();
    assert!(
        n <= MAX_STACK_DOF,
        "chains of more than {MAX_STACK_DOF} joints are not supported"
    );
    let zeros = [T::zero(); MAX_STACK_DOF];
    let v = v.unwrap_or(&zeros[..n]);
    if let Some(chain) = model.planar_chain() {
        planar_chain::inverse_dynamics(model, chain, data, v, None, true);
        return;
    }
    let mut q = [T::zero(); MAX_STACK_DOF];
    slides_at_kinematics(model, data, &mut q);
    rnea_from_kinematics(model, data, &q[..n], v, &zeros[..n], true);
}

/// Bias forces C(q, v) v + B v + G(q) into `data.tau`, at the last kinematics.
pub fn bias_at_kinematics<T: Real>(model: &RobotModel, data: &mut RobotData<T>, v: &[T]) {
    zero_acceleration(model, data, Some(v));
}

/// Gravity torque G(q) into `data.tau`, at the last kinematics.
pub fn gravity_at_kinematics<T: Real>(model: &RobotModel, data: &mut RobotData<T>) {
    zero_acceleration(model, data, None);
}

/// Forward kinematics at q, then the gravity torque G(q) into `data.tau`.
pub fn forward_kinematics_and_gravity<T: Real>(
    model: &RobotModel,
    data: &mut RobotData<T>,
    q: &[T],
) {
    forward_kinematics(model, data, q);
    gravity_at_kinematics(model, data);
}

/// Inverse dynamics from q directly (no forward kinematics needed):
/// `data.tau = M(q) a + C(q, v) v + B v + G(q)`, gravity only if `with_gravity`.
pub fn rnea<T: Real>(
    model: &RobotModel,
    data: &mut RobotData<T>,
    q: &[T],
    v: &[T],
    a: &[T],
    with_gravity: bool,
) {
    for (i, joint) in model.joints.iter().enumerate() {
        data.sin_cos[i] = if joint.is_revolute() {
            q[i].sin_cos()
        } else {
            (T::zero(), T::one())
        };
    }
    rnea_from_kinematics(model, data, q, v, a, with_gravity);
}

/// The rotation R(a, q) of a joint: none for a prismatic joint, about ±x, ±y or ±z (the sign
/// folded into sin q), or about a general unit axis.
#[derive(Clone, Copy)]
enum Turn {
    Slide,
    X(f64),
    Y(f64),
    Z(f64),
    General,
}

/// How a joint turns its child frame B relative to the parent frame P:
/// R_PB(q) = R_origin R(a, q).
#[derive(Clone, Copy)]
pub(crate) struct JointFrame<'a> {
    pub(crate) joint: &'a Joint,
    pub(crate) axis: Vector3<f64>,
    turn: Turn,
    origin_is_identity: bool,
}

impl<'a> JointFrame<'a> {
    #[inline(always)]
    pub(crate) fn of(joint: &'a Joint) -> Self {
        let a = joint.axis.into_inner();
        // The axis is a unit vector: two zero components make the third ±1.
        let turn = match joint.kind {
            JointKind::Prismatic => Turn::Slide,
            JointKind::Revolute { .. } if a.y == 0.0 && a.z == 0.0 => Turn::X(a.x),
            JointKind::Revolute { .. } if a.x == 0.0 && a.z == 0.0 => Turn::Y(a.y),
            JointKind::Revolute { .. } if a.x == 0.0 && a.y == 0.0 => Turn::Z(a.z),
            JointKind::Revolute { .. } => Turn::General,
        };
        Self {
            joint,
            axis: a,
            turn,
            origin_is_identity: joint.origin_is_identity,
        }
    }

    /// R(a, q) u = u cos q + (a × u) sin q + a (a·u)(1 − cos q), for (s, c) = (sin q, cos q).
    #[inline(always)]
    fn turn<T: Real>(&self, u: &Vector3<T>, s: T, c: T) -> Vector3<T> {
        let signed = |sign: f64| if sign < 0.0 { -s } else { s };
        match self.turn {
            Turn::Slide => *u,
            // About ±e_k the two other components turn in their plane.
            Turn::X(sign) => {
                let s = signed(sign);
                Vector3::new(u.x, u.y * c - u.z * s, u.z * c + u.y * s)
            }
            Turn::Y(sign) => {
                let s = signed(sign);
                Vector3::new(u.x * c + u.z * s, u.y, u.z * c - u.x * s)
            }
            Turn::Z(sign) => {
                let s = signed(sign);
                Vector3::new(u.x * c - u.y * s, u.y * c + u.x * s, u.z)
            }
            Turn::General => {
                let a = &self.axis;
                let a_cross_u = Vector3::new(
                    u.z * a.y - u.y * a.z,
                    u.x * a.z - u.z * a.x,
                    u.y * a.x - u.x * a.y,
                );
                let along = (u.x * a.x + u.y * a.y + u.z * a.z) * (T::one() - c);
                Vector3::new(
                    u.x * c + a_cross_u.x * s + along * a.x,
                    u.y * c + a_cross_u.y * s + along * a.y,
                    u.z * c + a_cross_u.z * s + along * a.z,
                )
            }
        }
    }

    /// R_PBᵀ u: a parent-frame vector in the child frame.
    #[inline(always)]
    pub(crate) fn in_child<T: Real>(&self, u: &Vector3<T>, s: T, c: T) -> Vector3<T> {
        let u = if self.origin_is_identity {
            *u
        } else {
            const_mat_tr_vec(&self.joint.origin_rotation, u)
        };
        self.turn(&u, -s, c)
    }

    /// R_PB u: a child-frame vector in the parent frame.
    #[inline(always)]
    pub(crate) fn in_parent<T: Real>(&self, u: &Vector3<T>, s: T, c: T) -> Vector3<T> {
        let u = self.turn(u, s, c);
        if self.origin_is_identity {
            u
        } else {
            const_mat_vec(&self.joint.origin_rotation, &u)
        }
    }

    /// Origin of a prismatic joint's child frame in the parent frame (m), at its slide `q`.
    #[inline(always)]
    pub(crate) fn origin<T: Real>(&self, q: T) -> Vector3<T> {
        let t = &self.joint.origin_translation;
        let slide = self.joint.origin_rotation * self.axis;
        Vector3::new(q * slide.x + t.x, q * slide.y + t.y, q * slide.z + t.z)
    }
}

/// `mᵀ v` for a constant matrix.
#[inline(always)]
fn const_mat_tr_vec<T: Real>(m: &Matrix3<f64>, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        v.x * m[(0, 0)] + v.y * m[(1, 0)] + v.z * m[(2, 0)],
        v.x * m[(0, 1)] + v.y * m[(1, 1)] + v.z * m[(2, 1)],
        v.x * m[(0, 2)] + v.y * m[(1, 2)] + v.z * m[(2, 2)],
    )
}

/// `a × b` with a constant `a`.
#[inline(always)]
fn const_cross<T: Real>(a: &Vector3<f64>, b: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        b.z * a.y - b.y * a.z,
        b.x * a.z - b.z * a.x,
        b.y * a.x - b.x * a.y,
    )
}

/// `a x` for a constant vector `a`.
#[inline(always)]
fn scaled<T: Real>(a: &Vector3<f64>, x: T) -> Vector3<T> {
    Vector3::new(x * a.x, x * a.y, x * a.z)
}

/// `aᵀ b` with a constant `a`.
#[inline(always)]
fn const_dot<T: Real>(a: &Vector3<f64>, b: &Vector3<T>) -> T {
    b.x * a.x + b.y * a.y + b.z * a.z
}

/// [`rnea`] with the joints' sines and cosines already in `data.sin_cos` at `q` (as
/// [`forward_kinematics`] or [`crate::kinematics::lift_kinematics`] leave them); `q` itself is
/// read only for the slides of prismatic joints. A planar chain runs the planar recursion
/// ([`super::planar_chain`]).
pub fn rnea_from_kinematics<T: Real>(
    model: &RobotModel,
    data: &mut RobotData<T>,
    q: &[T],
    v: &[T],
    a: &[T],
    with_gravity: bool,
) {
    let n = model.dof();
    debug_assert!(q.len() == n && v.len() == n && a.len() == n);
    if let Some(chain) = model.planar_chain() {
        planar_chain::inverse_dynamics(model, chain, data, v, Some(a), with_gravity);
        return;
    }
    let zero = Vector3::from_element(T::zero());
    let (mut w_p, mut wd_p) = (zero, zero);
    let mut a_p: Vector3<T> = if with_gravity {
        -lift_vec::<T>(&model.gravity)
    } else {
        zero
    };
    for (i, joint) in model.joints.iter().enumerate() {
        let frame = JointFrame::of(joint);
        let (s, c) = data.sin_cos[i];
        let acc_at_origin = match joint.kind {
            // r constant: ω̇ × r = −r × ω̇, ω × (ω × r) = −ω × (r × ω)
            JointKind::Revolute { .. } => {
                let t = &joint.origin_translation;
                a_p - const_cross(t, &wd_p) - cross(&w_p, &const_cross(t, &w_p))
            }
            JointKind::Prismatic => {
                let r = frame.origin(q[i]);
                a_p + cross(&wd_p, &r) + cross(&w_p, &cross(&w_p, &r))
            }
        };
        let w_in = frame.in_child(&w_p, s, c);
        let wd_in = frame.in_child(&wd_p, s, c);
        let mut acc = frame.in_child(&acc_at_origin, s, c);
        let axis = &frame.axis;
        let (w, wd) = match joint.kind {
            JointKind::Revolute { .. } => {
                let av = scaled(axis, v[i]);
                (w_in + av, wd_in + scaled(axis, a[i]) + cross(&w_in, &av))
            }
            JointKind::Prismatic => {
                acc += scaled(axis, a[i]) + cross(&w_in, &scaled(axis, v[i] * 2.0));
                (w_in, wd_in)
            }
        };
        let com = &joint.body.com;
        // ω̇ × c = −c × ω̇, ω × (ω × c) = −ω × (c × ω)
        let acc_com = acc - const_cross(com, &wd) - cross(&w, &const_cross(com, &w));
        let m = joint.body.mass;
        let force = acc_com.map(|x| x * m);
        let inertia = &joint.body.inertia;
        let moment = const_mat_vec(inertia, &wd) + cross(&w, &const_mat_vec(inertia, &w));
        data.force[i] = force;
        data.moment[i] = moment + const_cross(com, &force);
        w_p = w;
        wd_p = wd;
        a_p = acc;
    }
    for i in (0..n).rev() {
        if i + 1 < n {
            let child = JointFrame::of(&model.joints[i + 1]);
            let (s, c) = data.sin_cos[i + 1];
            let f = child.in_parent(&data.force[i + 1], s, c);
            let nm = child.in_parent(&data.moment[i + 1], s, c);
            let arm = match child.joint.kind {
                JointKind::Revolute { .. } => const_cross(&child.joint.origin_translation, &f),
                JointKind::Prismatic => cross(&child.origin(q[i + 1]), &f),
            };
            data.force[i] += f;
            data.moment[i] += nm + arm;
        }
        let joint = &model.joints[i];
        let axis = joint.axis.into_inner();
        let generalized = match joint.kind {
            JointKind::Revolute { .. } => const_dot(&axis, &data.moment[i]),
            JointKind::Prismatic => const_dot(&axis, &data.force[i]),
        };
        data.tau[i] = generalized + v[i] * joint.damping + a[i] * joint.armature;
    }
}
