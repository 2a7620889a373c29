//! Forward kinematics, the tool-position Jacobian and their tangents along joint-space
//! directions.
//!
//! The functions here run the general 3-D kinematics, in which each joint's rotation is a
//! product with its parent's (a joint about ±x, ±y, ±z with an unrotated origin turns two
//! columns of its parent's rotation in place instead). On a planar chain
//! ([`crate::RobotModel::is_planar`]) they run [`planar`] instead: the rotations are turns about
//! z whose angles add up, with the same numbers in every field they fill;
//! [`crate::RobotModel::without_planar_kernel`] keeps the general path.

pub mod planar;

use nalgebra::{Matrix3, Vector3};

use crate::{JointKind, Real, RobotData, RobotModel};

/// Forward kinematics shared by slaves and masters: joint positions to the tool position.
///
/// Implemented by URDF chains ([`RobotModel`]) and by closed-form models such as the paper's
/// master ([`crate::PantographMaster`]).
pub trait Kinematics {
    /// Number of joints n.
    fn dof(&self) -> usize;
    /// Tool position p_WE (m) at joint positions `q` (n).
    fn tool_position(&self, q: &[f64]) -> Vector3<f64>;
}

/// `m · v` for a constant matrix and a vector of scalars `T`.
#[inline(always)]
pub(crate) fn const_mat_vec<T: Real>(m: &Matrix3<f64>, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        v.x * m[(0, 0)] + v.y * m[(0, 1)] + v.z * m[(0, 2)],
        v.x * m[(1, 0)] + v.y * m[(1, 1)] + v.z * m[(1, 2)],
        v.x * m[(2, 0)] + v.y * m[(2, 1)] + v.z * m[(2, 2)],
    )
}

/// `a · b` for 3 × 3 matrices of scalars `T`, `b` of `T` or constant (`f64`), written out
/// (nalgebra's generic product goes through `Clone` and a zero-initialised accumulator, slower
/// for dual numbers).
#[inline(always)]
pub(crate) fn mat_mul<T: Real + std::ops::Mul<U, Output = T>, U: Copy>(
    a: &Matrix3<T>,
    b: &Matrix3<U>,
) -> Matrix3<T> {
    Matrix3::from_fn(|r, c| a[(r, 0)] * b[(0, c)] + a[(r, 1)] * b[(1, c)] + a[(r, 2)] * b[(2, c)])
}

/// `aᵀ · v` for a matrix of scalars `T`.
#[inline(always)]
pub(crate) fn mat_tr_vec<T: Real>(a: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        a[(0, 0)] * v.x + a[(1, 0)] * v.y + a[(2, 0)] * v.z,
        a[(0, 1)] * v.x + a[(1, 1)] * v.y + a[(2, 1)] * v.z,
        a[(0, 2)] * v.x + a[(1, 2)] * v.y + a[(2, 2)] * v.z,
    )
}

/// `a · v` for a matrix of scalars `T` and a vector of `T` or constant (`f64`).
#[inline(always)]
pub(crate) fn mat_vec<T: Real + std::ops::Mul<U, Output = T>, U: nalgebra::Scalar + Copy>(
    a: &Matrix3<T>,
    v: &Vector3<U>,
) -> Vector3<T> {
    Vector3::new(
        a[(0, 0)] * v.x + a[(0, 1)] * v.y + a[(0, 2)] * v.z,
        a[(1, 0)] * v.x + a[(1, 1)] * v.y + a[(1, 2)] * v.z,
        a[(2, 0)] * v.x + a[(2, 1)] * v.y + a[(2, 2)] * v.z,
    )
}

/// `a × b`.
#[inline(always)]
pub(crate) fn cross<T: Real>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        a.y * b.z - a.z * b.y,
        a.z * b.x - a.x * b.z,
        a.x * b.y - a.y * b.x,
    )
}

/// `a · b`.
#[inline(always)]
pub(crate) fn dot<T: Real>(a: &Vector3<T>, b: &Vector3<T>) -> T {
    a.x * b.x + a.y * b.y + a.z * b.z
}

#[inline(always)]
pub(crate) fn lift_vec<T: Real>(v: &Vector3<f64>) -> Vector3<T> {
    Vector3::new(T::cst(v.x), T::cst(v.y), T::cst(v.z))
}

/// The coordinate axis k and the sign of a revolute joint that turns about ±e_k with its frame
/// only shifted from its parent's (R_PB = R(±e_k, q), as every joint of a planar chain).
#[inline(always)]
fn coordinate_axis(joint: &crate::Joint) -> Option<(usize, f64)> {
    if !joint.origin_is_identity {
        return None;
    }
    let a = joint.axis.into_inner();
    // A unit axis with two zero components has ±1 as its third.
    (0..3)
        .find(|&k| a[(k + 1) % 3] == 0.0 && a[(k + 2) % 3] == 0.0)
        .map(|k| (k, a[k]))
}

/// R_WB = R_WP R(sign e_k, q) and the joint axis z = sign R_WB e_k (k = `K`), from
/// (s, c) = (sin q, cos q).
///
/// The two columns of R_WP about e_k turn in their plane and the third is kept: what the full
/// product R_WP (a aᵀ + c (I − a aᵀ) + s [a]×) gives, whose other terms are exact zeros and
/// ones here, with a fifth of its multiplications (the same numbers up to the sign of a zero).
#[inline(always)]
fn turned_about_axis<const K: usize, T: Real>(
    r_parent: &Matrix3<T>,
    sign: f64,
    s: T,
    c: T,
) -> (Matrix3<T>, Vector3<T>) {
    let s = if sign < 0.0 { -s } else { s };
    // Columns (u, w) = (e_{k+1}, e_{k+2}) of the turn: R(e_k, q) u = c u + s w, w ↦ −s u + c w.
    let (k, u, w) = (K, (K + 1) % 3, (K + 2) % 3);
    let mut rotation = *r_parent;
    for r in 0..3 {
        let (pu, pw) = (r_parent[(r, u)], r_parent[(r, w)]);
        rotation[(r, u)] = pu * c + pw * s;
        rotation[(r, w)] = pu * -s + pw * c;
    }
    let column = rotation.column(k);
    let axis = if sign < 0.0 {
        -column
    } else {
        column.into_owned()
    };
    (rotation, axis)
}

/// Forward kinematics at joint positions `q` (n).
///
/// Fills `data.sin_cos` (of each revolute joint's angle), `data.rotation`, `data.position`,
/// `data.axis`, `data.com`, `data.link_start`, `data.link_end`, `data.tool_rotation` and
/// `data.tool_position`. A planar chain runs [`planar`], which fills the same fields.
#[inline]
pub fn forward_kinematics<T: Real>(model: &RobotModel, data: &mut RobotData<T>, q: &[T]) {
    debug_assert_eq!(q.len(), model.dof());
    match model.planar_chain() {
        Some(chain) => planar::forward_kinematics(model, chain, data, q),
        None => general_forward_kinematics(model, data, q),
    }
}

/// [`forward_kinematics`] of a chain that is not planar (or kept on the general path).
fn general_forward_kinematics<T: Real>(model: &RobotModel, data: &mut RobotData<T>, q: &[T]) {
    let mut r_parent: Matrix3<T> = Matrix3::identity();
    let mut p_parent: Vector3<T> = Vector3::from_element(T::zero());
    for (i, joint) in model.joints.iter().enumerate() {
        let joint_point = p_parent + mat_vec(&r_parent, &joint.origin.translation.vector);
        let (rotation, axis) = match joint.kind {
            JointKind::Revolute { .. } => {
                let (s, c) = q[i].sin_cos();
                data.sin_cos[i] = (s, c);
                match coordinate_axis(joint) {
                    Some((0, sign)) => turned_about_axis::<0, T>(&r_parent, sign, s, c),
                    Some((1, sign)) => turned_about_axis::<1, T>(&r_parent, sign, s, c),
                    Some((_, sign)) => turned_about_axis::<2, T>(&r_parent, sign, s, c),
                    None => {
                        let local = Matrix3::from_fn(|r, k| {
                            c * joint.rot_cos[(r, k)]
                                + s * joint.rot_sin[(r, k)]
                                + joint.rot_const[(r, k)]
                        });
                        let rotation = mat_mul(&r_parent, &local);
                        (rotation, mat_vec(&rotation, &joint.axis))
                    }
                }
            }
            JointKind::Prismatic => {
                data.sin_cos[i] = (T::zero(), T::one());
                let rotation = mat_mul(&r_parent, &joint.rot_const.map(T::cst));
                (rotation, mat_vec(&rotation, &joint.axis))
            }
        };
        let position = match joint.kind {
            JointKind::Revolute { .. } => joint_point,
            JointKind::Prismatic => joint_point + axis * q[i],
        };
        data.com[i] = position + mat_vec(&rotation, &joint.body.com);
        data.link_start[i] = joint_point;
        data.rotation[i] = rotation;
        data.position[i] = position;
        data.axis[i] = axis;
        r_parent = rotation;
        p_parent = position;
    }
    let tool_rotation = model.tool_offset.rotation.to_rotation_matrix().into_inner();
    data.tool_position = p_parent + mat_vec(&r_parent, &model.tool_offset.translation.vector);
    data.tool_rotation = mat_mul(&r_parent, &tool_rotation);
    let n = model.dof();
    for i in 0..n - 1 {
        data.link_end[i] = data.link_start[i + 1];
    }
    data.link_end[n - 1] = data.tool_position;
}

/// The tool-position Jacobian ∂p_WE/∂q (3 × n) into `data.jacobian`.
///
/// Needs `data` filled by [`forward_kinematics`] at the same q. Column i is z_i × (p_WE − p_WBi)
/// for a revolute joint and z_i for a prismatic one ([`planar`] on a planar chain).
pub fn tool_jacobian<T: Real>(model: &RobotModel, data: &mut RobotData<T>) {
    if let Some(chain) = model.planar_chain() {
        return planar::tool_jacobian(chain, data);
    }
    for (i, joint) in model.joints.iter().enumerate() {
        let z = data.axis[i];
        let column = match joint.kind {
            JointKind::Revolute { .. } => cross(&z, &(data.tool_position - data.position[i])),
            JointKind::Prismatic => z,
        };
        data.jacobian.set_column(i, &column);
    }
}

impl Kinematics for RobotModel {
    fn dof(&self) -> usize {
        RobotModel::dof(self)
    }

    fn tool_position(&self, q: &[f64]) -> Vector3<f64> {
        let mut pose = nalgebra::Isometry3::identity();
        for (joint, &qi) in self.joints.iter().zip(q) {
            let motion = match joint.kind {
                JointKind::Revolute { .. } => nalgebra::Isometry3::from_parts(
                    nalgebra::Translation3::identity(),
                    nalgebra::UnitQuaternion::from_axis_angle(&joint.axis, qi),
                ),
                JointKind::Prismatic => nalgebra::Isometry3::translation(
                    joint.axis.x * qi,
                    joint.axis.y * qi,
                    joint.axis.z * qi,
                ),
            };
            pose = pose * joint.origin * motion;
        }
        (pose * self.tool_offset).translation.vector
    }
}

/// Which kinematic quantities [`lift_kinematics`] lifts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lift {
    /// Link start and end points, body origins and the tool position.
    Points,
    /// Also the joint axes: enough for the tool Jacobian.
    Jacobian,
    /// Also rotations and centres of mass: enough for the world-frame dynamics.
    Full,
}

/// The kinematics in `data` (f64, from [`forward_kinematics`]) lifted into dual numbers whose
/// derivative parts are their exact directional derivatives along the joint-space directions
/// `direction(k, i)` (direction k, joint i; k < N).
///
/// The tangent of a chain's kinematics along δq is its velocity kinematics with q̇ = δq: body
/// i turns at ω_i = Σ_{j≤i} z_j δq_j (revolute j) and its origin moves at
/// v_i = v_{i−1} + ω_{i−1} × (p_i − p_{i−1}) (+ z_i δq_i for a prismatic joint); then
/// dR_i = ω_i × R_i (column by column), dz_i = ω_i × z_i and any point c of body i moves at v_i + ω_i × (c − p_i).
/// One O(n) recursion per direction replaces running the whole forward kinematics in dual
/// numbers, which costs several times more; the results are identical (tests compare them).
///
/// `parts` says how much is lifted: the link points and tool position (what the objective
/// needs), also the joint axes (the Jacobian), or everything. The joints' sines and cosines are
/// always lifted: [`crate::dynamics::rnea_from_kinematics`] reads q through them. A planar chain
/// runs [`planar`], which lifts the same fields.
pub fn lift_kinematics<const N: usize>(
    model: &RobotModel,
    data: &RobotData<f64>,
    direction: impl Fn(usize, usize) -> f64,
    parts: Lift,
    out: &mut RobotData<crate::scalar::Dual<N>>,
) {
    if let Some(chain) = model.planar_chain() {
        return planar::lift_kinematics(chain, data, direction, parts, out);
    }
    use crate::scalar::Dual;
    let points_only = parts == Lift::Points;
    let full = parts == Lift::Full;
    let n = model.dof();
    let jet3 = |p: &Vector3<f64>| {
        Vector3::new(
            Dual::<N>::constant(p.x),
            Dual::constant(p.y),
            Dual::constant(p.z),
        )
    };
    let set = |v: &mut Vector3<Dual<N>>, k: usize, d: Vector3<f64>| {
        v.x.eps[k] = d.x;
        v.y.eps[k] = d.y;
        v.z.eps[k] = d.z;
    };
    // The velocity kinematics of each direction k, joint by joint: ω_k and v_k of the body.
    let mut omega = [Vector3::zeros(); N];
    let mut velocity = [Vector3::zeros(); N];
    let mut previous = Vector3::zeros();
    for (i, joint) in model.joints.iter().enumerate() {
        let p = data.position[i];
        let z = data.axis[i];
        let to_start = data.link_start[i] - previous;
        let to_origin = p - previous;
        let revolute = joint.is_revolute();
        let (sn, cs) = data.sin_cos[i];
        let (mut s_jet, mut c_jet) = (Dual::<N>::constant(sn), Dual::<N>::constant(cs));
        let mut position = jet3(&p);
        let mut link_start = jet3(&data.link_start[i]);
        for k in 0..N {
            let dq = direction(k, i);
            if revolute {
                s_jet.eps[k] = cs * dq;
                c_jet.eps[k] = -sn * dq;
            }
            let (w, v) = (&mut omega[k], &mut velocity[k]);
            let start_velocity = *v + w.cross(&to_start);
            *v += w.cross(&to_origin);
            if revolute {
                *w += z * dq;
            } else {
                *v += z * dq;
            }
            set(&mut position, k, *v);
            set(&mut link_start, k, start_velocity);
        }
        out.sin_cos[i] = (s_jet, c_jet);
        out.position[i] = position;
        out.link_start[i] = link_start;
        if !points_only {
            let mut axis = jet3(&z);
            for (k, w) in omega.iter().enumerate() {
                set(&mut axis, k, w.cross(&z));
            }
            out.axis[i] = axis;
        }
        if full {
            let (mut com, r) = (jet3(&data.com[i]), &data.rotation[i]);
            let mut rotation = r.map(Dual::constant);
            for (k, (w, v)) in omega.iter().zip(&velocity).enumerate() {
                set(&mut com, k, *v + w.cross(&(data.com[i] - p)));
                for c in 0..3 {
                    let d = w.cross(&r.column(c).into_owned());
                    for row in 0..3 {
                        rotation[(row, c)].eps[k] = d[row];
                    }
                }
            }
            out.com[i] = com;
            out.rotation[i] = rotation;
        }
        previous = p;
    }
    // The tool, carried by the last body.
    let mut tool = jet3(&data.tool_position);
    for (k, (w, v)) in omega.iter().zip(&velocity).enumerate() {
        set(&mut tool, k, *v + w.cross(&(data.tool_position - previous)));
    }
    out.tool_position = tool;
    if full {
        let mut tool_rotation = data.tool_rotation.map(Dual::constant);
        for (k, w) in omega.iter().enumerate() {
            for c in 0..3 {
                let d = w.cross(&data.tool_rotation.column(c).into_owned());
                for row in 0..3 {
                    tool_rotation[(row, c)].eps[k] = d[row];
                }
            }
        }
        out.tool_rotation = tool_rotation;
    }
    for i in 0..n - 1 {
        out.link_end[i] = out.link_start[i + 1];
    }
    out.link_end[n - 1] = out.tool_position;
}

#[cfg(test)]
mod tests {
    use nalgebra::{Isometry3, UnitQuaternion};

    use super::*;
    use crate::{Inertial, Joint};

    /// The turn about ±e_k is the general product R_WP (a aᵀ + c (I − a aᵀ) + s [a]×), entry for
    /// entry, and its axis is R_WB a; a joint with a rotated origin takes the general product.
    #[test]
    fn the_turn_about_a_coordinate_axis_is_the_general_product() {
        let parent = UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0)
            .to_rotation_matrix()
            .into_inner();
        for k in 0..3 {
            for sign in [1.0, -1.0] {
                let mut axis = Vector3::zeros();
                axis[k] = 2.0 * sign;
                let joint = Joint::revolute("j", Isometry3::identity(), axis, Inertial::massless())
                    .unwrap();
                assert_eq!(coordinate_axis(&joint), Some((k, sign)));
                for q in [0.0, 0.7, -2.9, 3.5] {
                    let (s, c) = f64::sin_cos(q);
                    let local = Matrix3::from_fn(|r, j| {
                        c * joint.rot_cos[(r, j)]
                            + s * joint.rot_sin[(r, j)]
                            + joint.rot_const[(r, j)]
                    });
                    let general = mat_mul(&parent, &local);
                    let (turned, z) = match k {
                        0 => turned_about_axis::<0, f64>(&parent, sign, s, c),
                        1 => turned_about_axis::<1, f64>(&parent, sign, s, c),
                        _ => turned_about_axis::<2, f64>(&parent, sign, s, c),
                    };
                    assert_eq!(turned, general, "axis {k}, sign {sign}, q = {q}");
                    assert_eq!(z, mat_vec(&general, &joint.axis), "axis {k}, q = {q}");
                }
            }
        }
        let tilted = Isometry3::rotation(Vector3::new(0.0, 0.2, 0.0));
        let joint = Joint::revolute("j", tilted, Vector3::z(), Inertial::massless()).unwrap();
        assert_eq!(coordinate_axis(&joint), None);
        let skew = Joint::revolute(
            "j",
            Isometry3::identity(),
            Vector3::new(0.0, 1.0, 1.0),
            Inertial::massless(),
        )
        .unwrap();
        assert_eq!(coordinate_axis(&skew), None);
    }
}
