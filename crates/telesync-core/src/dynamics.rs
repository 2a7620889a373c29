//! Rigid-body dynamics of a serial chain: M(q) q̈ + C(q, q̇) q̇ + B q̇ + G(q) = τ (eq 3).
//!
//! Recursions run in the world frame W. The rotor inertia (armature) of each joint adds to the
//! diagonal of M; viscous friction B q̇ is part of the bias.

use nalgebra::{Matrix3, Vector3};

use crate::kinematics::{
    const_mat_vec, cross, dot, forward_kinematics, lift_vec, mat_mul_const, mat_tr_vec, mat_vec,
};
use crate::{cholesky, JointKind, ModelError, Real, RobotData, RobotModel};

/// Recursive Newton–Euler inverse dynamics at the configuration of the last
/// [`forward_kinematics`] call: `data.tau = M(q) a + C(q, v) v + B v + G(q)`, the gravity term
/// only if `with_gravity`.
pub fn rnea_at_kinematics<T: Real>(
    model: &RobotModel,
    data: &mut RobotData<T>,
    v: &[T],
    a: &[T],
    with_gravity: bool,
) {
    let n = model.dof();
    debug_assert!(v.len() == n && a.len() == n);
    let zero = Vector3::from_element(T::zero());
    let (mut w_p, mut wd_p, mut p_p) = (zero, zero, zero);
    // The base accelerates upward at −g: gravity enters every body as an inertial force.
    let mut a_p: Vector3<T> = if with_gravity {
        -lift_vec::<T>(&model.gravity)
    } else {
        zero
    };
    for (i, joint) in model.joints.iter().enumerate() {
        let r = data.position[i] - p_p;
        let z = data.axis[i];
        let mut acc = a_p + cross(&wd_p, &r) + cross(&w_p, &cross(&w_p, &r));
        let (w, wd) = match joint.kind {
            JointKind::Revolute { .. } => {
                let zv = z * v[i];
                (w_p + zv, wd_p + z * a[i] + cross(&w_p, &zv))
            }
            JointKind::Prismatic => {
                acc += z * a[i] + cross(&w_p, &(z * v[i])).map(|x| x * 2.0);
                (w_p, wd_p)
            }
        };
        let c = data.com[i] - data.position[i];
        let acc_com = acc + cross(&wd, &c) + cross(&w, &cross(&w, &c));
        let m = joint.body.mass;
        data.force[i] = acc_com.map(|x| x * m);
        // Euler's equation in the body frame: I ω̇ + ω × I ω, rotated back to W.
        let rot = &data.rotation[i];
        let w_b = mat_tr_vec(rot, &w);
        let wd_b = mat_tr_vec(rot, &wd);
        let inertia = &joint.body.inertia;
        let iw = const_mat_vec(inertia, &w_b);
        let iwd = const_mat_vec(inertia, &wd_b);
        let moment_com = mat_vec(rot, &(iwd + cross(&w_b, &iw)));
        data.moment[i] = moment_com + cross(&c, &data.force[i]);
        data.omega[i] = w;
        data.omega_dot[i] = wd;
        data.accel[i] = acc;
        w_p = w;
        wd_p = wd;
        a_p = acc;
        p_p = data.position[i];
    }
    // Backward pass: f_i and n_i (about p_WBi) accumulate the bodies outboard of joint i.
    for i in (0..n).rev() {
        if i + 1 < n {
            let f_next = data.force[i + 1];
            let arm = data.position[i + 1] - data.position[i];
            let n_next = data.moment[i + 1] + cross(&arm, &f_next);
            data.force[i] += f_next;
            data.moment[i] += n_next;
        }
        let joint = &model.joints[i];
        let generalized = match joint.kind {
            JointKind::Revolute { .. } => dot(&data.axis[i], &data.moment[i]),
            JointKind::Prismatic => dot(&data.axis[i], &data.force[i]),
        };
        data.tau[i] = generalized + v[i] * joint.damping + a[i] * joint.armature;
    }
}

/// Inverse dynamics τ = M(q) a + C(q, v) v + B v + G(q) into `data.tau`.
pub fn inverse_dynamics<T: Real>(
    model: &RobotModel,
    data: &mut RobotData<T>,
    q: &[T],
    v: &[T],
    a: &[T],
) {
    forward_kinematics(model, data, q);
    rnea_at_kinematics(model, data, v, a, true);
}

/// Bias forces C(q, v) v + B v + G(q) into `data.tau`, at the last kinematics.
pub fn bias_at_kinematics<T: Real>(model: &RobotModel, data: &mut RobotData<T>, v: &[T]) {
    // Zero accelerations, on the stack: a chain longer than this uses the general path.
    const STACK: usize = 64;
    let n = model.dof();
    assert!(
        n <= STACK,
        "chains of more than {STACK} joints are not supported"
    );
    let zeros = [T::zero(); STACK];
    rnea_at_kinematics(model, data, v, &zeros[..n], true);
}

/// Gravity torque G(q) into `data.tau`, at the last kinematics.
pub fn gravity_at_kinematics<T: Real>(model: &RobotModel, data: &mut RobotData<T>) {
    const STACK: usize = 64;
    let n = model.dof();
    assert!(
        n <= STACK,
        "chains of more than {STACK} joints are not supported"
    );
    let zeros = [T::zero(); STACK];
    rnea_at_kinematics(model, data, &zeros[..n], &zeros[..n], true);
}

/// The mass matrix M(q) (n × n, rotor inertia on the diagonal) into `data.mass_matrix`, by the
/// composite-rigid-body algorithm at the last kinematics.
pub fn mass_matrix_at_kinematics<T: Real>(model: &RobotModel, data: &mut RobotData<T>) {
    let n = model.dof();
    // Composite bodies C_j = bodies j..n−1: mass, centre of mass and inertia about it, in W.
    for j in (0..n).rev() {
        let joint = &model.joints[j];
        let m = T::cst(joint.body.mass);
        let rot = &data.rotation[j];
        let i_world = rotate_inertia(rot, &joint.body.inertia);
        let (mass, com, inertia) = if j + 1 < n {
            let (m2, c2, i2) = (
                data.composite_mass[j + 1],
                data.composite_com[j + 1],
                data.composite_inertia[j + 1],
            );
            let total = m + m2;
            if total.value() == 0.0 {
                (total, data.com[j], i_world + i2)
            } else {
                let c = (data.com[j] * m + c2 * m2) / total;
                let d1 = data.com[j] - c;
                let d2 = c2 - c;
                (total, c, i_world + i2 + steiner(&d1, m) + steiner(&d2, m2))
            }
        } else {
            (m, data.com[j], i_world)
        };
        data.composite_mass[j] = mass;
        data.composite_com[j] = com;
        data.composite_inertia[j] = inertia;
    }
    for j in 0..n {
        let zj = data.axis[j];
        let (mass, com) = (data.composite_mass[j], data.composite_com[j]);
        // Momentum of C_j under a unit rate of joint j: linear h, angular about its com l_c.
        let (h, l_c) = match model.joints[j].kind {
            JointKind::Revolute { .. } => (
                cross(&zj, &(com - data.position[j])) * mass,
                mat_vec(&data.composite_inertia[j], &zj),
            ),
            JointKind::Prismatic => (zj * mass, Vector3::from_element(T::zero())),
        };
        for i in 0..=j {
            let zi = data.axis[i];
            let mij = match model.joints[i].kind {
                JointKind::Revolute { .. } => {
                    dot(&zi, &(l_c + cross(&(com - data.position[i]), &h)))
                }
                JointKind::Prismatic => dot(&zi, &h),
            };
            data.mass_matrix[(i, j)] = mij;
            data.mass_matrix[(j, i)] = mij;
        }
        data.mass_matrix[(j, j)] += T::cst(model.joints[j].armature);
    }
}

/// R I Rᵀ for a constant symmetric I: R I by constants, then the six distinct entries of the
/// symmetric product (a third of the scalar products of two general 3 × 3 products).
#[inline(always)]
fn rotate_inertia<T: Real>(r: &Matrix3<T>, inertia: &Matrix3<f64>) -> Matrix3<T> {
    let ri = mat_mul_const(r, inertia);
    let mut w = Matrix3::from_element(T::zero());
    for a in 0..3 {
        for b in a..3 {
            let x = ri[(a, 0)] * r[(b, 0)] + ri[(a, 1)] * r[(b, 1)] + ri[(a, 2)] * r[(b, 2)];
            w[(a, b)] = x;
            w[(b, a)] = x;
        }
    }
    w
}

/// m (|d|² I − d dᵀ): the parallel-axis shift of a point mass m at offset d.
#[inline(always)]
fn steiner<T: Real>(d: &Vector3<T>, m: T) -> Matrix3<T> {
    let dd = dot(d, d);
    Matrix3::from_fn(|r, c| {
        let diag = if r == c { dd } else { T::zero() };
        (diag - d[r] * d[c]) * m
    })
}

/// The mass matrix M(q) into `data.mass_matrix`.
pub fn mass_matrix<T: Real>(model: &RobotModel, data: &mut RobotData<T>, q: &[T]) {
    forward_kinematics(model, data, q);
    mass_matrix_at_kinematics(model, data);
}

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

/// [`forward_dynamics`] with `data`'s kinematics already at `q`.
pub fn forward_dynamics_at_kinematics<T: Real>(
    model: &RobotModel,
    data: &mut RobotData<T>,
    q: &[T],
    v: &[T],
    tau: &[T],
) -> Result<(), ModelError> {
    mass_matrix_at_kinematics(model, data);
    const STACK: usize = 64;
    let n = model.dof();
    assert!(
        n <= STACK,
        "chains of more than {STACK} joints are not supported"
    );
    let zeros = [T::zero(); STACK];
    rnea_from_kinematics(model, data, q, v, &zeros[..n], true);
    for i in 0..model.dof() {
        data.qdd[i] = tau[i] - data.tau[i];
    }
    cholesky::factor(&data.mass_matrix, &mut data.mass_cholesky)?;
    cholesky::solve_in_place(&data.mass_cholesky, &mut data.qdd);
    Ok(())
}

/// Kinetic energy ½ vᵀ M v (J, rotor inertia included), from `data.mass_matrix`.
pub fn kinetic_energy_from_mass_matrix<T: Real>(data: &RobotData<T>, v: &[T]) -> T {
    let n = data.dof();
    let mut e = T::zero();
    for i in 0..n {
        for j in 0..n {
            e += v[i] * data.mass_matrix[(i, j)] * v[j];
        }
    }
    e * 0.5
}

/// Potential energy −Σ mᵢ gᵀ cᵢ (J, zero with every centre of mass at the base origin), at the
/// last kinematics.
pub fn potential_energy_at_kinematics<T: Real>(model: &RobotModel, data: &RobotData<T>) -> T {
    let g = lift_vec::<T>(&model.gravity);
    let mut e = T::zero();
    for (i, joint) in model.joints.iter().enumerate() {
        e -= dot(&g, &data.com[i]) * joint.body.mass;
    }
    e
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

/// R(a, q)ᵀ u = u cos q + (u × a) sin q + a (a·u)(1 − cos q), for a constant unit axis a.
#[inline(always)]
fn rotate_back<T: Real>(u: &Vector3<T>, a: &Vector3<f64>, s: T, c: T) -> Vector3<T> {
    let cross_ua = Vector3::new(
        u.y * a.z - u.z * a.y,
        u.z * a.x - u.x * a.z,
        u.x * a.y - u.y * a.x,
    );
    let along = (u.x * a.x + u.y * a.y + u.z * a.z) * (T::one() - c);
    Vector3::new(
        u.x * c + cross_ua.x * s + along * a.x,
        u.y * c + cross_ua.y * s + along * a.y,
        u.z * c + cross_ua.z * s + along * a.z,
    )
}

/// R(a, q) u = u cos q + (a × u) sin q + a (a·u)(1 − cos q).
#[inline(always)]
fn rotate<T: Real>(u: &Vector3<T>, a: &Vector3<f64>, s: T, c: T) -> Vector3<T> {
    rotate_back(u, a, -s, c)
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

/// Recursive Newton–Euler inverse dynamics in body frames, from q directly (no forward
/// kinematics needed): `data.tau = M(q) a + C(q, v) v + B v + G(q)`, gravity only if
/// `with_gravity`.
///
/// Every body's velocities, accelerations and forces are expressed in its own frame, where its
/// centre of mass and inertia are constant and a joint's motion is a rotation about a constant
/// axis; q enters only through sin q and cos q of each joint. With dual numbers this costs about
/// half of the world-frame recursion [`rnea_at_kinematics`], whose rotations carry derivatives
/// in all nine entries. Both give the same torques (tested).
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

/// [`rnea`] with the joints' sines and cosines already in `data.sin_cos` (as
/// [`forward_kinematics`] or [`crate::kinematics::lift_kinematics`] leave them at `q`).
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
    let zero = Vector3::from_element(T::zero());
    let (mut w_p, mut wd_p) = (zero, zero);
    let mut a_p: Vector3<T> = if with_gravity {
        -lift_vec::<T>(&model.gravity)
    } else {
        zero
    };
    for (i, joint) in model.joints.iter().enumerate() {
        let axis = joint.axis.into_inner();
        let t = &joint.origin_translation;
        // Origin of this body in the parent frame, and the parent's motion carried to it.
        let (r, sc): (Vector3<T>, (T, T)) = match joint.kind {
            JointKind::Revolute { .. } => (lift_vec::<T>(t), q[i].sin_cos()),
            JointKind::Prismatic => {
                let slide = joint.origin_rotation * axis;
                (
                    Vector3::new(
                        q[i] * slide.x + t.x,
                        q[i] * slide.y + t.y,
                        q[i] * slide.z + t.z,
                    ),
                    (T::zero(), T::one()),
                )
            }
        };
        data.sin_cos[i] = sc;
        let acc_at_origin = a_p + cross(&wd_p, &r) + cross(&w_p, &cross(&w_p, &r));
        let (s, c) = sc;
        let rb = |u: &Vector3<T>| -> Vector3<T> {
            let u = const_mat_tr_vec(&joint.origin_rotation, u);
            match joint.kind {
                JointKind::Revolute { .. } => rotate_back(&u, &axis, s, c),
                JointKind::Prismatic => u,
            }
        };
        let w_in = rb(&w_p);
        let wd_in = rb(&wd_p);
        let mut acc = rb(&acc_at_origin);
        let axis_t = lift_vec::<T>(&axis);
        let (w, wd) = match joint.kind {
            JointKind::Revolute { .. } => {
                let av = axis_t * v[i];
                (w_in + av, wd_in + axis_t * a[i] + cross(&w_in, &av))
            }
            JointKind::Prismatic => {
                acc += axis_t * a[i] + cross(&w_in, &(axis_t * v[i])).map(|x| x * 2.0);
                (w_in, wd_in)
            }
        };
        let com = &joint.body.com;
        let acc_com =
            acc + const_cross(com, &wd).map(|x| -x) + cross(&w, &const_cross(com, &w)).map(|x| -x);
        // (ω̇ × c = −c × ω̇, ω × (ω × c) = −ω × (c × ω))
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
            let child = &model.joints[i + 1];
            let (s, c) = data.sin_cos[i + 1];
            let axis = child.axis.into_inner();
            let to_parent = |u: &Vector3<T>| -> Vector3<T> {
                let u = match child.kind {
                    JointKind::Revolute { .. } => rotate(u, &axis, s, c),
                    JointKind::Prismatic => *u,
                };
                const_mat_vec(&child.origin_rotation, &u)
            };
            let f = to_parent(&data.force[i + 1]);
            let nm = to_parent(&data.moment[i + 1]);
            let t = &child.origin_translation;
            let r: Vector3<T> = match child.kind {
                JointKind::Revolute { .. } => lift_vec::<T>(t),
                JointKind::Prismatic => {
                    let slide = child.origin_rotation * axis;
                    let qc = q[i + 1];
                    Vector3::new(qc * slide.x + t.x, qc * slide.y + t.y, qc * slide.z + t.z)
                }
            };
            data.force[i] += f;
            data.moment[i] += nm + cross(&r, &f);
        }
        let joint = &model.joints[i];
        let axis = joint.axis.into_inner();
        let generalized = match joint.kind {
            JointKind::Revolute { .. } => {
                data.moment[i].x * axis.x + data.moment[i].y * axis.y + data.moment[i].z * axis.z
            }
            JointKind::Prismatic => {
                data.force[i].x * axis.x + data.force[i].y * axis.y + data.force[i].z * axis.z
            }
        };
        data.tau[i] = generalized + v[i] * joint.damping + a[i] * joint.armature;
    }
}
