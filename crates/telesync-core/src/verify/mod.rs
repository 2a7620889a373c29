//! Physical-consistency checks of a model: what any rigid-body model must obey.
//!
//! - The residual checks (this file) return what they measure, for tests to compare with a
//!   tolerance: M(q) symmetric positive definite, its columns M e_j = ID(q, 0, e_j) − G(q), the
//!   skew symmetry vᵀ (Ṁ − 2C) v = 0, no rise of the energy along a free motion (τ = 0),
//!   the Jacobian and the dual-number derivatives of q̈(q, v, τ) against central differences.
//! - [`rnea_at_kinematics`]: Newton–Euler inverse dynamics in the world frame, written apart from
//!   the body-frame recursion of [`crate::dynamics`]: the oracle the two are compared with.
//! - [`check_dynamics`]: whether forward dynamics is defined for a chain (M(q) positive definite
//!   at some sampled q), which model loaders run before accepting a chain.
//!
//! Random configurations come from the seeded [`crate::rng::SplitMix64`].

mod check_dynamics;
mod world_frame_rnea;

pub use check_dynamics::check_dynamics;
pub use world_frame_rnea::rnea_at_kinematics;

use nalgebra::{DMatrix, DVector};

use crate::dynamics::{
    bias_at_kinematics, forward_dynamics, gravity_at_kinematics, kinetic_energy_from_mass_matrix,
    mass_matrix, mass_matrix_at_kinematics, potential_energy_at_kinematics,
};
use crate::integrate::{rk4_step, Rk4Stages};
use crate::kinematics::{forward_kinematics, tool_jacobian};
use crate::scalar::{derivative, seeded, Dual};
use crate::{RobotData, RobotModel};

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
