//! The joint-space mass matrix M(q) by the composite-rigid-body algorithm, in the world frame W.
//!
//! Composite body C_j = bodies j..n−1 (mass, centre of mass, inertia about it); column j of M is
//! the momentum of C_j under a unit rate of joint j, projected on the axes of joints i ≤ j:
//! M_ij = z_iᵀ (l_j + (c_j − p_i) × h_j) for revolute i, z_iᵀ h_j for prismatic i. The rotor
//! inertia of joint j adds to M_jj.

use nalgebra::{Matrix3, Vector3};

use crate::kinematics::{cross, dot, forward_kinematics, mat_mul, mat_vec};
use crate::{JointKind, Real, RobotData, RobotModel};

/// The mass matrix M(q) (n × n, rotor inertia on the diagonal) into `data.mass_matrix`, by the
/// composite-rigid-body algorithm at the last kinematics (its rotations, points and axes; for a
/// planar chain, which runs [`super::planar_chain`], the joints' sines and cosines).
pub fn mass_matrix_at_kinematics<T: Real>(model: &RobotModel, data: &mut RobotData<T>) {
    if let Some(chain) = model.planar_chain() {
        super::planar_chain::mass_matrix(model, chain, data);
        return;
    }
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
    let ri = mat_mul(r, inertia);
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
