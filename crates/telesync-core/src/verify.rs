//! Physical-consistency checks of a model: what any rigid-body model must obey.
//!
//! Each check returns the measured residual so that tests can compare it with a tolerance.
//! [`rnea_at_kinematics`], a Newton–Euler recursion in the world frame written apart from the
//! body-frame one the dynamics use, is the oracle the two are compared with. Random configurations come from a seeded SplitMix64 generator,
//! written here so that the numerical core needs no random-number crate.

use nalgebra::{DMatrix, DVector, Vector3};

use crate::dynamics::{
    bias_at_kinematics, forward_dynamics, gravity_at_kinematics, kinetic_energy_from_mass_matrix,
    mass_matrix, mass_matrix_at_kinematics, potential_energy_at_kinematics,
};
use crate::integrate::{rk4_step, Rk4Stages};
use crate::kinematics::{
    const_mat_vec, cross, dot, forward_kinematics, lift_vec, mat_tr_vec, mat_vec, tool_jacobian,
};
use crate::scalar::{derivative, seeded, Dual};
use crate::{JointKind, Real, RobotData, RobotModel};

/// A small seeded generator (SplitMix64) of uniform numbers.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
    /// A vector of n uniform numbers in [lo, hi).
    pub fn vector(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
}

/// Largest asymmetry |M − Mᵀ| and smallest eigenvalue of M at q.
pub fn mass_matrix_symmetry_and_min_eigenvalue(model: &RobotModel, q: &[f64]) -> (f64, f64) {
    let mut data = RobotData::<f64>::new(model);
    mass_matrix(model, &mut data, q);
    let m = &data.mass_matrix;
    let asym = (m - m.transpose()).abs().max();
    let min_eig = m.clone().symmetric_eigenvalues().min();
    (asym, min_eig)
}

/// Largest difference between the CRBA mass matrix and its columns by inverse dynamics,
/// M e_j = ID(q, 0, e_j) − G(q).
pub fn mass_matrix_vs_inverse_dynamics(model: &RobotModel, q: &[f64]) -> f64 {
    let n = model.dof();
    let mut data = RobotData::<f64>::new(model);
    forward_kinematics(model, &mut data, q);
    mass_matrix_at_kinematics(model, &mut data);
    gravity_at_kinematics(model, &mut data);
    let g = data.tau.clone();
    let zeros = vec![0.0; n];
    let mut worst: f64 = 0.0;
    for j in 0..n {
        let mut a = vec![0.0; n];
        a[j] = 1.0;
        rnea_at_kinematics(model, &mut data, &zeros, &a, true);
        for i in 0..n {
            worst = worst.max((data.tau[i] - g[i] - data.mass_matrix[(i, j)]).abs());
        }
    }
    worst
}

/// vᵀ (Ṁ − 2C) v at (q, v), with Ṁ = dM/dt along v by a dual number and C v = bias − G − B v.
/// Returns the value and the scale vᵀ Ṁ v it is compared with.
pub fn skew_symmetry_residual(model: &RobotModel, q: &[f64], v: &[f64]) -> (f64, f64) {
    let n = model.dof();
    let mut dual = RobotData::<Dual<1>>::new(model);
    let qd: Vec<Dual<1>> = q.iter().zip(v).map(|(&qi, &vi)| seeded(qi, [vi])).collect();
    mass_matrix(model, &mut dual, &qd);
    let m_dot = DMatrix::from_fn(n, n, |i, j| derivative(&dual.mass_matrix[(i, j)], 0));
    let mut data = RobotData::<f64>::new(model);
    forward_kinematics(model, &mut data, q);
    bias_at_kinematics(model, &mut data, v);
    let bias = data.tau.clone();
    gravity_at_kinematics(model, &mut data);
    let vv = DVector::from_column_slice(v);
    let friction = DVector::from_fn(n, |i, _| model.joints[i].damping * v[i]);
    let c_v = bias - &data.tau - friction;
    let v_mdot_v = vv.dot(&(&m_dot * &vv));
    (v_mdot_v - 2.0 * vv.dot(&c_v), v_mdot_v.abs().max(1e-12))
}

/// Total energy (J) along a motion integrated with RK4 at step `dt` for `duration` s, τ = 0.
/// Returns (initial, final, largest rise above the initial value at any step).
pub fn free_motion_energy(
    model: &RobotModel,
    q0: &[f64],
    v0: &[f64],
    dt: f64,
    duration: f64,
) -> (f64, f64, f64) {
    let n = model.dof();
    let mut data = RobotData::<f64>::new(model);
    let tau = vec![0.0; n];
    let energy = |data: &mut RobotData<f64>, q: &[f64], v: &[f64]| {
        mass_matrix(model, data, q);
        kinetic_energy_from_mass_matrix(data, v) + potential_energy_at_kinematics(model, data)
    };
    let (mut q, mut v) = (q0.to_vec(), v0.to_vec());
    let mut stages = Rk4Stages::new(n);
    let e0 = energy(&mut data, &q, &v);
    let mut rise: f64 = 0.0;
    let steps = (duration / dt).round() as usize;
    for _ in 0..steps {
        rk4_step(&mut q, &mut v, &mut stages, dt, |q, v, qdd| {
            forward_dynamics(model, &mut data, q, v, &tau)?;
            qdd.copy_from_slice(data.qdd.as_slice());
            Ok::<(), crate::ModelError>(())
        })
        .expect("mass matrix stays positive definite");
        let e = energy(&mut data, &q, &v);
        rise = rise.max(e - e0);
    }
    (e0, energy(&mut data, &q, &v), rise)
}

/// Largest relative difference between the Jacobian and central differences of the tool
/// position (step h).
pub fn jacobian_vs_finite_differences(model: &RobotModel, q: &[f64], h: f64) -> f64 {
    let n = model.dof();
    let mut data = RobotData::<f64>::new(model);
    forward_kinematics(model, &mut data, q);
    tool_jacobian(model, &mut data);
    let jac = data.jacobian.clone();
    let mut worst: f64 = 0.0;
    for j in 0..n {
        let mut qp = q.to_vec();
        let mut qm = q.to_vec();
        qp[j] += h;
        qm[j] -= h;
        forward_kinematics(model, &mut data, &qp);
        let pp = data.tool_position;
        forward_kinematics(model, &mut data, &qm);
        let fd = (pp - data.tool_position) / (2.0 * h);
        let scale = jac.column(j).norm().max(1e-3);
        worst = worst.max((fd - jac.column(j)).norm() / scale);
    }
    worst
}

/// Largest relative difference between dual-number derivatives of the forward dynamics
/// q̈(q, v, τ) along the 3n unit directions (8 at a time) and central differences (step h).
pub fn forward_dynamics_derivatives_vs_finite_differences(
    model: &RobotModel,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    h: f64,
) -> f64 {
    const K: usize = 8;
    let n = model.dof();
    let x0: Vec<f64> = q.iter().chain(v).chain(tau).copied().collect();
    let mut f64_data = RobotData::<f64>::new(model);
    let mut eval = |x: &[f64]| -> DVector<f64> {
        forward_dynamics(model, &mut f64_data, &x[..n], &x[n..2 * n], &x[2 * n..]).unwrap();
        f64_data.qdd.clone()
    };
    let mut dual = RobotData::<Dual<K>>::new(model);
    let mut worst: f64 = 0.0;
    for start in (0..3 * n).step_by(K) {
        let xd: Vec<Dual<K>> = x0
            .iter()
            .enumerate()
            .map(|(i, &x)| {
                let mut eps = [0.0; K];
                if i >= start && i < start + K {
                    eps[i - start] = 1.0;
                }
                seeded(x, eps)
            })
            .collect();
        forward_dynamics(model, &mut dual, &xd[..n], &xd[n..2 * n], &xd[2 * n..]).unwrap();
        for k in 0..K.min(3 * n - start) {
            let mut xp = x0.clone();
            let mut xm = x0.clone();
            xp[start + k] += h;
            xm[start + k] -= h;
            let fd = (eval(&xp) - eval(&xm)) / (2.0 * h);
            let ad = DVector::from_fn(n, |i, _| derivative(&dual.qdd[i], k));
            let scale = ad.norm().max(1.0);
            worst = worst.max((fd - ad).norm() / scale);
        }
    }
    worst
}

/// The test oracle of the body-frame recursion: Newton–Euler inverse dynamics in the world frame
/// W at the configuration of the last [`forward_kinematics`] call,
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
