//! The kinematics of a planar chain: its forward kinematics, tool Jacobian and their tangents
//! along joint-space directions, in plane geometry.
//!
//! On a planar chain ([`crate::RobotModel::is_planar`]) every joint turns about ±e_z of its
//! frame and every joint frame is only turned about z from its parent's, so every body turns
//! about the base's z axis. With θ_i the angle of body i about z (θ_0 = 0 for the base) and
//! σ_i = ±1 the sign of joint i's axis σ_i e_z, θ₀ᵢ the angle of its origin rotation and
//! t_i = (t_x, t_y, t_z) its origin offset in the parent frame:
//!
//! - θ_i = θ_{i−1} + θ₀ᵢ + σ_i q_i, carried as (cos θ_i, sin θ_i) by the angle-sum formulas from
//!   (sin q_i, cos q_i), the one sine and cosine each joint needs;
//! - R_WBi = R_z(θ_i) = [[cos θ_i, −sin θ_i, 0], [sin θ_i, cos θ_i, 0], [0, 0, 1]] and the joint
//!   axis z_i = σ_i e_z;
//! - p_i = p_{i−1} + R_z(θ_{i−1}) t_i: the points move in the plane, each body at its constant
//!   height Σ_{j≤i} t_jz; a body point c (centre of mass, tool offset) is at p_i + R_z(θ_i) c;
//!   R_WE = R_z(θ_n) R_BE;
//! - the Jacobian's column i, z_i × (p_E − p_i) = σ_i (−(p_E − p_i)_y, (p_E − p_i)_x, 0): in the
//!   plane, nothing along z.
//!
//! The tangents along a joint-space direction δq are the velocity kinematics at q̇ = δq, as in
//! [`super::lift_kinematics`], with every angular velocity a number about z: ω_i = Σ_{j≤i} σ_j
//! δq_j, v_i = v_{i−1} + ω_{i−1} e_z × (p_i − p_{i−1}), and a point c of body i moves at
//! v_i + ω_i e_z × (c − p_i), where e_z × d = (−d_y, d_x, 0). The joint axes keep their
//! direction (dz_i = ω_i e_z × σ_i e_z = 0) and the rotations' columns move as
//! dR e_k = ω_i e_z × R e_k.
//!
//! Every product is the general path's with its exact zeros and ones left out, in the same
//! order: where no joint frame is turned the numbers are the general path's to the last bit
//! (the paper's slave), and otherwise to the rounding of the origin rotations' products. An
//! axis or origin rotation found planar with components off z within the detection's tolerance
//! (1e-12) is read as exactly ±e_z or exactly about z. `tests/planar_kinematics.rs` compares
//! both paths on random chains.

use nalgebra::{Matrix3, Vector3};

use crate::model::{PlanarChain, PlanarJoint};
use crate::scalar::{seeded, Dual};
use crate::size::Dim;
use crate::{Real, RobotData, RobotModel};

use super::Lift;

/// σ x for σ = ±1.
#[inline(always)]
fn signed<T: Real>(sign: f64, x: T) -> T {
    if sign < 0.0 {
        -x
    } else {
        x
    }
}

/// R_z(θ) u for (c, s) = (cos θ, sin θ) and a constant u: the in-plane part turned, u_z kept.
#[inline(always)]
fn turn<T: Real>(c: T, s: T, u: &Vector3<f64>) -> (T, T) {
    (c * u.x - s * u.y, s * u.x + c * u.y)
}

/// p + R_z(θ) u, for a point p of scalars `T` and a constant offset u.
#[inline(always)]
fn displaced<T: Real>(p: &Vector3<T>, c: T, s: T, u: &Vector3<f64>) -> Vector3<T> {
    let (x, y) = turn(c, s, u);
    Vector3::new(p.x + x, p.y + y, p.z + u.z)
}

/// (cos, sin) of body i's angle θ_i = θ_{i−1} + θ₀ + σ q from its parent's (c, s) and the
/// joint's (sin q, cos q).
#[inline(always)]
fn child_angle<T: Real>(joint: &PlanarJoint, (c, s): (T, T), (sq, cq): (T, T)) -> (T, T) {
    let (cl, sl) = joint.joint_turn(cq, signed(joint.sign, sq));
    (c * cl - s * sl, s * cl + c * sl)
}

/// R_z(θ) from (cos θ, sin θ).
#[inline(always)]
fn rotation_about_z<T: Real>(c: T, s: T) -> Matrix3<T> {
    let (zero, one) = (T::zero(), T::one());
    Matrix3::new(c, -s, zero, s, c, zero, zero, zero, one)
}

/// R_z(θ) B for (cos θ, sin θ) and a constant matrix B.
#[inline(always)]
fn turned_matrix<T: Real>(c: T, s: T, b: &Matrix3<f64>) -> Matrix3<T> {
    Matrix3::from_fn(|r, k| match r {
        0 => c * b[(0, k)] - s * b[(1, k)],
        1 => s * b[(0, k)] + c * b[(1, k)],
        _ => T::cst(b[(2, k)]),
    })
}

/// [`super::forward_kinematics`] for a planar chain: fills the same fields with the same
/// numbers (see the module documentation).
pub(crate) fn forward_kinematics<T: Real>(
    model: &RobotModel,
    chain: &PlanarChain,
    data: &mut RobotData<T>,
    q: &[T],
) {
    crate::size::with_size!(model.dof(), |n| forward_kinematics_sized(
        n, model, chain, data, q
    ))
}

/// [`forward_kinematics`] for n joints.
#[inline(always)]
fn forward_kinematics_sized<N: Dim, T: Real>(
    n: N,
    model: &RobotModel,
    chain: &PlanarChain,
    data: &mut RobotData<T>,
    q: &[T],
) {
    // Every buffer cut to n, so that the loop indexes without bounds checks.
    let n = n.value();
    let (joints, planar, q) = (&model.joints[..n], &chain.joints[..n], &q[..n]);
    let sin_cos = &mut data.sin_cos[..n];
    let (rotation, axis) = (&mut data.rotation[..n], &mut data.axis[..n]);
    let (position, com) = (&mut data.position[..n], &mut data.com[..n]);
    let (link_start, link_end) = (&mut data.link_start[..n], &mut data.link_end[..n]);
    // The sines and cosines first: no value of the recursion is live across the calls.
    for (sin_cos, q) in sin_cos.iter_mut().zip(q) {
        *sin_cos = q.sin_cos();
    }
    let (mut c, mut s) = (T::one(), T::zero());
    let mut p_parent: Vector3<T> = Vector3::from_element(T::zero());
    for i in 0..n {
        let point = displaced(&p_parent, c, s, &joints[i].origin.translation.vector);
        (c, s) = child_angle(&planar[i], (c, s), sin_cos[i]);
        com[i] = displaced(&point, c, s, &joints[i].body.com);
        link_start[i] = point;
        if i > 0 {
            link_end[i - 1] = point;
        }
        position[i] = point;
        rotation[i] = rotation_about_z(c, s);
        axis[i] = Vector3::new(T::zero(), T::zero(), T::cst(planar[i].sign));
        p_parent = point;
    }
    let tool_rotation = model.tool_offset.rotation.to_rotation_matrix().into_inner();
    data.tool_position = displaced(&p_parent, c, s, &model.tool_offset.translation.vector);
    data.tool_rotation = turned_matrix(c, s, &tool_rotation);
    link_end[n - 1] = data.tool_position;
}

/// [`super::tool_jacobian`] for a planar chain: column i is σ_i e_z × (p_WE − p_WBi).
pub(crate) fn tool_jacobian<T: Real>(chain: &PlanarChain, data: &mut RobotData<T>) {
    // Every buffer cut to n, so that the loop indexes without bounds checks.
    let n = chain.joints.len();
    let tool = data.tool_position;
    let (joints, position) = (&chain.joints[..n], &data.position[..n]);
    let columns = data.jacobian.as_mut_slice()[..3 * n].chunks_exact_mut(3);
    for ((column, joint), p) in columns.zip(joints).zip(position) {
        // σ x as the product by σ = ±1.
        let d = tool - p;
        column[0] = -d.y * joint.sign;
        column[1] = d.x * joint.sign;
        column[2] = T::zero();
    }
}

/// ω e_z × d in the plane: (−ω d_y, ω d_x).
#[inline(always)]
fn turning(omega: f64, d: &Vector3<f64>) -> [f64; 2] {
    [-(omega * d.y), omega * d.x]
}

/// A constant point lifted, its derivative along direction k the in-plane velocity
/// `velocity(k)` (none along z).
#[inline(always)]
fn lifted_point<const N: usize>(
    p: &Vector3<f64>,
    velocity: impl Fn(usize) -> [f64; 2],
) -> Vector3<Dual<N>> {
    let mut lifted = Vector3::new(
        Dual::<N>::constant(p.x),
        Dual::constant(p.y),
        Dual::constant(p.z),
    );
    for k in 0..N {
        let [vx, vy] = velocity(k);
        lifted.x.eps[k] = vx;
        lifted.y.eps[k] = vy;
    }
    lifted
}

/// A constant rotation R lifted, column c's derivative along direction k ω_k e_z × R e_c.
#[inline(always)]
fn lifted_rotation<const N: usize>(r: &Matrix3<f64>, omega: &[f64; N]) -> Matrix3<Dual<N>> {
    let mut lifted = r.map(Dual::<N>::constant);
    for (k, &w) in omega.iter().enumerate() {
        for c in 0..3 {
            let [dx, dy] = turning(w, &r.column(c).into_owned());
            lifted[(0, c)].eps[k] = dx;
            lifted[(1, c)].eps[k] = dy;
        }
    }
    lifted
}

/// [`super::lift_kinematics`] for a planar chain: fills the same fields with the same numbers
/// (see the module documentation).
pub(crate) fn lift_kinematics<const N: usize>(
    chain: &PlanarChain,
    data: &RobotData<f64>,
    direction: impl Fn(usize, usize) -> f64,
    parts: Lift,
    out: &mut RobotData<Dual<N>>,
) {
    // The f64 kinematics and the lifted buffers cut to n, so that the loop indexes without
    // bounds checks.
    let n = chain.joints.len();
    let (joints, sin_cos) = (&chain.joints[..n], &data.sin_cos[..n]);
    let (position, axis) = (&data.position[..n], &data.axis[..n]);
    let (com, rotation) = (&data.com[..n], &data.rotation[..n]);
    let out_sin_cos = &mut out.sin_cos[..n];
    let (out_position, out_axis) = (&mut out.position[..n], &mut out.axis[..n]);
    let (out_com, out_rotation) = (&mut out.com[..n], &mut out.rotation[..n]);
    let (link_start, link_end) = (&mut out.link_start[..n], &mut out.link_end[..n]);
    // Each direction k's angular velocity about z and its body origin's in-plane velocity.
    let mut omega = [0.0; N];
    let mut velocity = [[0.0; 2]; N];
    let mut previous = Vector3::zeros();
    for i in 0..n {
        let p = position[i];
        let to_origin = p - previous;
        let (sn, cs) = sin_cos[i];
        let (mut s_jet, mut c_jet) = (Dual::<N>::constant(sn), Dual::<N>::constant(cs));
        for k in 0..N {
            let dq = direction(k, i);
            s_jet.eps[k] = cs * dq;
            c_jet.eps[k] = -sn * dq;
            let [dx, dy] = turning(omega[k], &to_origin);
            velocity[k][0] += dx;
            velocity[k][1] += dy;
            omega[k] += signed(joints[i].sign, dq);
        }
        out_sin_cos[i] = (s_jet, c_jet);
        // A revolute joint's point is its body's origin: the link starts there, and the
        // previous link ends there.
        let lifted = lifted_point(&p, |k| velocity[k]);
        out_position[i] = lifted;
        link_start[i] = lifted;
        if i > 0 {
            link_end[i - 1] = lifted;
        }
        if parts != Lift::Points {
            out_axis[i] = axis[i].map(Dual::constant);
        }
        if parts == Lift::Full {
            let to_com = com[i] - p;
            out_com[i] = lifted_point(&com[i], |k| {
                let [dx, dy] = turning(omega[k], &to_com);
                [velocity[k][0] + dx, velocity[k][1] + dy]
            });
            out_rotation[i] = lifted_rotation(&rotation[i], &omega);
        }
        previous = p;
    }
    // The tool, carried by the last body.
    let to_tool = data.tool_position - previous;
    out.tool_position = lifted_point(&data.tool_position, |k| {
        let [dx, dy] = turning(omega[k], &to_tool);
        [velocity[k][0] + dx, velocity[k][1] + dy]
    });
    link_end[n - 1] = out.tool_position;
    if parts == Lift::Full {
        out.tool_rotation = lifted_rotation(&data.tool_rotation, &omega);
    }
}

/// What [`lift_kinematics`] lifts for [`Lift::Points`], for a chain of N joints known when
/// compiled and K directions, on the stack.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LiftedPoints<const N: usize, const K: usize> {
    /// (sin q_i, cos q_i) of each joint.
    pub(crate) sin_cos: [(Dual<K>, Dual<K>); N],
    /// Body origins p_WBi (m): link i starts at body i's and ends at body i + 1's or the tool.
    pub(crate) position: [Vector3<Dual<K>>; N],
    /// Tool position p_WE (m).
    pub(crate) tool_position: Vector3<Dual<K>>,
}

impl<const N: usize, const K: usize> LiftedPoints<N, K> {
    /// Zeros.
    pub(crate) fn zero() -> Self {
        Self {
            sin_cos: [(Dual::constant(0.0), Dual::constant(0.0)); N],
            position: [Vector3::from_element(Dual::constant(0.0)); N],
            tool_position: Vector3::from_element(Dual::constant(0.0)),
        }
    }

    /// The far end of link i < N: the next body's origin, the tool for the last link.
    #[inline(always)]
    pub(crate) fn link_end(&self, i: usize) -> &Vector3<Dual<K>> {
        if i + 1 < N {
            &self.position[i + 1]
        } else {
            &self.tool_position
        }
    }
}

/// [`lift_kinematics`] for [`Lift::Points`] on a chain of N joints known when compiled, along
/// the K directions `direction[i][k]` (joint i, direction k), of axis signs σ_i `signs`, into
/// `lifted`'s arrays rather than `RobotData`'s vectors.
#[inline(always)]
pub(crate) fn lift_points<const N: usize, const K: usize>(
    signs: &[f64; N],
    data: &RobotData<f64>,
    direction: &[[f64; K]; N],
    lifted: &mut LiftedPoints<N, K>,
) {
    let (sin_cos, position) = (&data.sin_cos[..N], &data.position[..N]);
    // Each direction k's angular velocity about z and its body origin's in-plane velocity,
    // direction by direction in arrays (σ q̇ as the product by σ = ±1).
    let mut omega = [0.0; K];
    let (mut velocity_x, mut velocity_y) = ([0.0; K], [0.0; K]);
    let mut previous = Vector3::zeros();
    for i in 0..N {
        let p = position[i];
        let to_origin = p - previous;
        let (sn, cs) = sin_cos[i];
        let (mut s_eps, mut c_eps) = ([0.0; K], [0.0; K]);
        for k in 0..K {
            let dq = direction[i][k];
            s_eps[k] = cs * dq;
            c_eps[k] = -sn * dq;
            let [dx, dy] = turning(omega[k], &to_origin);
            velocity_x[k] += dx;
            velocity_y[k] += dy;
            omega[k] += signs[i] * dq;
        }
        lifted.sin_cos[i] = (seeded(sn, s_eps), seeded(cs, c_eps));
        lifted.position[i] = Vector3::new(
            seeded(p.x, velocity_x),
            seeded(p.y, velocity_y),
            Dual::constant(p.z),
        );
        previous = p;
    }
    let (tool, to_tool) = (data.tool_position, data.tool_position - previous);
    let (mut tool_x, mut tool_y) = ([0.0; K], [0.0; K]);
    for k in 0..K {
        let [dx, dy] = turning(omega[k], &to_tool);
        (tool_x[k], tool_y[k]) = (velocity_x[k] + dx, velocity_y[k] + dy);
    }
    lifted.tool_position = Vector3::new(
        seeded(tool.x, tool_x),
        seeded(tool.y, tool_y),
        Dual::constant(tool.z),
    );
}

/// [`tool_jacobian`] at lifted points of a chain of N joints known when compiled, of axis
/// signs σ_i `signs`: column i (3) is σ_i e_z × (p_WE − p_WBi), on the stack.
#[inline(always)]
pub(crate) fn tool_jacobian_of_points<T: Real, const N: usize>(
    signs: &[f64; N],
    position: &[Vector3<T>; N],
    tool: &Vector3<T>,
) -> [[T; 3]; N] {
    std::array::from_fn(|i| {
        let (dx, dy) = (tool.x - position[i].x, tool.y - position[i].y);
        [signed(signs[i], -dy), signed(signs[i], dx), T::zero()]
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robots::{paper_slave, uniform_chain};
    use crate::scalar::seeded;
    use crate::size::Dyn;
    use crate::{Inertial, Joint};
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    /// Where no joint frame is turned, the planar tool Jacobian is the general one, bit for bit
    /// up to the sign of a zero (`==` on f64: ±0 are equal, a NaN is not), in f64 and on dual
    /// numbers: the paper's slave and chains of 1 to 6 joints.
    #[test]
    fn the_planar_tool_jacobian_is_the_general_one_bit_for_bit() {
        let mut models = vec![paper_slave()];
        models.extend((1..=6).map(uniform_chain));
        for model in models {
            let n = model.dof();
            let general = model.clone().without_planar_kernel();
            for state in 0..5 {
                let q: Vec<f64> = (0..n)
                    .map(|i| 2.0 * (0.7 * i as f64 + 1.1 * state as f64).sin())
                    .collect();
                let (mut ours, mut theirs) = (RobotData::new(&model), RobotData::new(&general));
                crate::kinematics::forward_kinematics(&model, &mut ours, &q);
                crate::kinematics::forward_kinematics(&general, &mut theirs, &q);
                ours.jacobian.fill(f64::NAN);
                crate::kinematics::tool_jacobian(&model, &mut ours);
                crate::kinematics::tool_jacobian(&general, &mut theirs);
                assert_eq!(ours.jacobian, theirs.jacobian, "n = {n}, state {state}");
                assert!(theirs.jacobian.row(0).iter().all(|x| x.abs() > 1e-6));
                let direction = |k: usize, i: usize| 0.3 * (k as f64 + 1.0) - 0.2 * i as f64;
                let lifted = |model: &RobotModel, data: &RobotData<f64>| {
                    let mut lifted = RobotData::<Dual<2>>::new(model);
                    crate::kinematics::lift_kinematics(
                        model,
                        data,
                        direction,
                        Lift::Jacobian,
                        &mut lifted,
                    );
                    crate::kinematics::tool_jacobian(model, &mut lifted);
                    lifted.jacobian
                };
                assert_eq!(lifted(&model, &ours), lifted(&general, &theirs));
            }
        }
    }

    /// A planar chain of n links with turned origins, axes ±e_z and bodies off the links' line.
    fn turned_chain(n: usize) -> RobotModel {
        let joints = (0..n)
            .map(|i| {
                let angle = [0.0, 0.7, -2.1][i % 3];
                let origin = Isometry3::from_parts(
                    Translation3::new(0.1 + 0.02 * i as f64, -0.03 * i as f64, 0.01),
                    UnitQuaternion::from_euler_angles(0.0, 0.0, angle),
                );
                let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
                let body = Inertial {
                    mass: 0.5,
                    com: Vector3::new(0.05, 0.01 * i as f64, 0.02),
                    ..Inertial::massless()
                };
                Joint::revolute(format!("j{i}"), origin, Vector3::z() * sign, body).unwrap()
            })
            .collect();
        let tool = Isometry3::from_parts(
            Translation3::new(0.08, 0.02, -0.01),
            UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1),
        );
        RobotModel::new("turned", "base", "tool", joints, tool, -9.81 * Vector3::y()).unwrap()
    }

    /// Every field the forward kinematics fills, flattened.
    fn fields<T: Real>(data: &RobotData<T>) -> Vec<T> {
        let points = [
            &data.position,
            &data.axis,
            &data.com,
            &data.link_start,
            &data.link_end,
        ];
        let mut all: Vec<T> = data.sin_cos.iter().flat_map(|&(s, c)| [s, c]).collect();
        all.extend(data.rotation.iter().flat_map(|r| r.iter().copied()));
        all.extend(
            points
                .iter()
                .flat_map(|p| p.iter().flat_map(|v| v.iter().copied())),
        );
        all.extend(data.tool_rotation.iter().copied());
        all.extend(data.tool_position.iter().copied());
        all
    }

    /// The forward kinematics at the chain's size known when compiled are the same body's at
    /// the size read at run time, bit for bit, in every field, in f64 and dual numbers: chains
    /// of 1 to 9 joints, straight and with turned origins and axes −e_z.
    #[test]
    fn the_forward_kinematics_at_a_compile_time_size_are_the_run_time_sizes_bit_for_bit() {
        let mut models = vec![paper_slave()];
        models.extend((1..=9).map(uniform_chain));
        models.extend((1..=9).map(turned_chain));
        let mut checked = 0;
        for model in &models {
            let chain = model.planar_chain().expect("a planar chain");
            let n = model.dof();
            for k in 0..20 {
                let q: Vec<f64> = (0..n)
                    .map(|i| 3.0 * (0.37 * k as f64 + 1.3 * i as f64).sin())
                    .collect();
                let (mut fixed, mut run_time) = (RobotData::new(model), RobotData::new(model));
                forward_kinematics(model, chain, &mut fixed, &q);
                forward_kinematics_sized(Dyn(n), model, chain, &mut run_time, &q);
                let (fixed, run_time) = (fields(&fixed), fields(&run_time));
                let bits = |x: &[f64]| x.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&fixed), bits(&run_time), "n = {n}, q = {q:?}");
                assert!(fixed.iter().all(|x| x.is_finite()));
                let q: Vec<Dual<2>> = q
                    .iter()
                    .enumerate()
                    .map(|(i, &q)| seeded(q, [1.0, i as f64 - 0.5]))
                    .collect();
                let (mut fixed, mut run_time) = (RobotData::new(model), RobotData::new(model));
                forward_kinematics(model, chain, &mut fixed, &q);
                forward_kinematics_sized(Dyn(n), model, chain, &mut run_time, &q);
                let parts = |x: &[Dual<2>]| {
                    x.iter()
                        .flat_map(|d| [d.re, d.eps[0], d.eps[1]])
                        .map(f64::to_bits)
                        .collect::<Vec<_>>()
                };
                assert_eq!(parts(&fields(&fixed)), parts(&fields(&run_time)), "n = {n}");
                checked += 1;
            }
        }
        assert_eq!(checked, 20 * models.len());
        assert_eq!(models[18].planar_chain().unwrap().joints.len(), 9);
        assert!(models[18].planar_chain().unwrap().joints[1].origin_turned);
    }
}
