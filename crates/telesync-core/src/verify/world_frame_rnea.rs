//! Newton–Euler inverse dynamics in the world frame W: the oracle the body-frame recursion of
//! [`crate::dynamics::newton_euler`] is checked against.
//!
//! Every quantity is in W, read from the kinematics (rotations R_WBi, axes z_i, origins p_i and
//! centres of mass c_i). Outward, from the base accelerating at −g: ω_i = ω_λ + z_i q̇_i,
//! ω̇_i = ω̇_λ + z_i q̈_i + ω_λ × z_i q̇_i for a revolute joint (a prismatic one adds
//! z_i q̈_i + 2 ω_λ × z_i q̇_i to the origin's acceleration), a_i = a_λ + ω̇_λ × r + ω_λ × (ω_λ × r);
//! the body's force m a_c and moment I ω̇ + ω × I ω (Euler's equation in the body frame, turned to
//! W), about p_i. Inward, f_i and n_i gather the outboard bodies; τ_i = z_i · n_i (revolute) or
//! z_i · f_i (prismatic), plus b_i q̇_i + J_i q̈_i.

use nalgebra::Vector3;

use crate::kinematics::{const_mat_vec, cross, dot, lift_vec, mat_tr_vec, mat_vec};
use crate::{JointKind, Real, RobotData, RobotModel};

/// The test oracle of the body-frame recursion: Newton–Euler inverse dynamics in the world frame
/// W at the configuration of the last [`crate::kinematics::forward_kinematics`] call,
/// `data.tau = M(q) a + C(q, v) v + B v + G(q)`, the gravity term only if `with_gravity`.
///
/// Written independently of [`crate::dynamics::rnea_from_kinematics`]: every quantity in W, from
/// the world-frame rotations, axes and centres of mass of the kinematics.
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
