//! The model layer obeys rigid-body physics: tested on the paper's slave and on a spatial chain
//! with revolute and prismatic joints, tilted axes and full inertia tensors.

use nalgebra::Vector3;
use telesync_core::dynamics::{
    forward_kinematics_and_gravity, mass_matrix, potential_energy_at_kinematics,
};
use telesync_core::kinematics::forward_kinematics;
use telesync_core::rng::SplitMix64;
use telesync_core::robots::{paper_slave, spatial_chain};
use telesync_core::verify::*;
use telesync_core::{Inertial, Kinematics, PantographMaster, RobotData, RobotModel};

fn models() -> Vec<RobotModel> {
    vec![paper_slave(), spatial_chain()]
}

#[test]
fn the_planar_slave_tool_follows_the_closed_form_of_eq_18() {
    let slave = paper_slave();
    assert!((slave.tool_position(&[0.0; 3]) - Vector3::new(0.0, -0.452, 0.0)).norm() < 1e-12);
    let l = [0.20, 0.15, 0.102];
    let mut rng = SplitMix64::new(1);
    for _ in 0..100 {
        let q = rng.vector(3, -3.0, 3.0);
        let (mut x, mut y, mut angle) = (0.0, 0.0, 0.0);
        for i in 0..3 {
            angle += q[i];
            x -= l[i] * angle.sin();
            y -= l[i] * angle.cos();
        }
        let mut data = RobotData::<f64>::new(&slave);
        forward_kinematics(&slave, &mut data, &q);
        assert!((data.tool_position - Vector3::new(x, y, 0.0)).norm() < 1e-12);
        assert!((slave.tool_position(&q) - data.tool_position).norm() < 1e-12);
    }
}

#[test]
fn the_master_of_eq_17_starts_at_the_papers_initial_point() {
    let master = PantographMaster::default();
    let p = master.tool_position(&[0.0, std::f64::consts::FRAC_PI_2, 0.0]);
    assert!((p - Vector3::new(0.26, -0.25, 0.0)).norm() < 1e-12, "{p}");
    // Its inverse returns the same branch and round-trips across the writing area.
    let q = master.inverse_planar(0.26, -0.25).unwrap();
    assert!((q[1] - std::f64::consts::FRAC_PI_2).abs() < 1e-12 && q[2].abs() < 1e-12);
    for (x, y) in [(0.10, -0.28), (0.18, -0.30), (0.26, -0.25)] {
        let q = master.inverse_planar(x, y).unwrap();
        assert!((master.tool_position(&q) - Vector3::new(x, y, 0.0)).norm() < 1e-12);
    }
    assert!(master.inverse_planar(0.6, 0.0).is_none(), "beyond reach");
}

#[test]
fn the_mass_matrix_is_symmetric_positive_definite_and_matches_inverse_dynamics() {
    for model in models() {
        let mut rng = SplitMix64::new(2);
        for _ in 0..20 {
            let q = rng.vector(model.dof(), -2.5, 2.5);
            let (asym, min_eig) = mass_matrix_symmetry_and_min_eigenvalue(&model, &q);
            assert!(asym < 1e-14, "{}: asymmetry {asym}", model.name);
            assert!(
                min_eig > 0.0,
                "{}: smallest eigenvalue {min_eig}",
                model.name
            );
            let diff = mass_matrix_vs_inverse_dynamics(&model, &q);
            assert!(
                diff < 1e-12,
                "{}: CRBA and RNEA differ by {diff}",
                model.name
            );
        }
    }
}

#[test]
fn coriolis_forces_do_no_work_m_dot_minus_2c_is_skew_symmetric() {
    for model in models() {
        let mut rng = SplitMix64::new(3);
        for _ in 0..20 {
            let q = rng.vector(model.dof(), -2.5, 2.5);
            let v = rng.vector(model.dof(), -3.0, 3.0);
            let (residual, scale) = skew_symmetry_residual(&model, &q, &v);
            assert!(
                residual.abs() < 1e-10 * scale.max(1.0),
                "{}: {residual} vs {scale}",
                model.name
            );
        }
    }
}

#[test]
fn a_frictionless_free_motion_keeps_its_energy() {
    for mut model in models() {
        for joint in &mut model.joints {
            joint.damping = 0.0;
        }
        let n = model.dof();
        let mut rng = SplitMix64::new(4);
        let (q0, v0) = (rng.vector(n, -1.0, 1.0), rng.vector(n, -2.0, 2.0));
        let (e0, e1, _) = free_motion_energy(&model, &q0, &v0, 1e-4, 1.0);
        assert!(
            (e1 - e0).abs() < 1e-7 * e0.abs().max(1.0),
            "{}: {e0} J → {e1} J",
            model.name
        );
    }
}

#[test]
fn with_friction_energy_only_decreases() {
    for model in models() {
        let n = model.dof();
        let mut rng = SplitMix64::new(5);
        let (q0, v0) = (rng.vector(n, -1.0, 1.0), rng.vector(n, -2.0, 2.0));
        let (e0, e1, rise) = free_motion_energy(&model, &q0, &v0, 1e-4, 1.0);
        assert!(
            e1 < e0 - 1e-3,
            "{}: friction must dissipate ({e0} → {e1})",
            model.name
        );
        assert!(rise <= 1e-9, "{}: energy rose by {rise} J", model.name);
    }
}

#[test]
fn the_jacobian_and_dual_number_derivatives_match_central_differences() {
    for model in models() {
        let n = model.dof();
        let mut rng = SplitMix64::new(6);
        for _ in 0..5 {
            let q = rng.vector(n, -2.0, 2.0);
            let v = rng.vector(n, -2.0, 2.0);
            let tau = rng.vector(n, -1.0, 1.0);
            let jac = jacobian_vs_finite_differences(&model, &q, 1e-7);
            assert!(jac < 1e-6, "{}: Jacobian error {jac}", model.name);
            let fd = forward_dynamics_derivatives_vs_finite_differences(&model, &q, &v, &tau, 1e-6);
            assert!(
                fd < 1e-5,
                "{}: forward-dynamics derivative error {fd}",
                model.name
            );
        }
    }
}

#[test]
fn the_planar_slave_gravity_torque_matches_the_hand_derivation() {
    let slave = paper_slave();
    let (l, m, g) = ([0.20, 0.15, 0.102], [0.60, 0.40, 0.20], 9.81);
    let mut rng = SplitMix64::new(7);
    let mut data = RobotData::<f64>::new(&slave);
    for _ in 0..20 {
        let q = rng.vector(3, -3.0, 3.0);
        let (s1, s12, s123) = (q[0].sin(), (q[0] + q[1]).sin(), (q[0] + q[1] + q[2]).sin());
        // G = ∂/∂q of the potential g Σ mᵢ yᵢ, with yᵢ the height of each mid-link.
        let g3 = g * m[2] * l[2] / 2.0 * s123;
        let g2 = g * (m[1] * l[1] / 2.0 * s12 + m[2] * (l[1] * s12 + l[2] / 2.0 * s123));
        let g1 = g
            * (m[0] * l[0] / 2.0 * s1
                + m[1] * (l[0] * s1 + l[1] / 2.0 * s12)
                + m[2] * (l[0] * s1 + l[1] * s12 + l[2] / 2.0 * s123));
        forward_kinematics_and_gravity(&slave, &mut data, &q);
        for (i, expected) in [g1, g2, g3].into_iter().enumerate() {
            assert!(
                (data.tau[i] - expected).abs() < 1e-12,
                "G[{i}] = {} ≠ {expected}",
                data.tau[i]
            );
        }
        // And G is the gradient of the potential energy.
        let error = gravity_vs_potential_gradient(&slave, &q);
        assert!(error < 1e-7, "G against ∂V/∂q: {error}");
    }
}

/// Largest |G_i(q) − ∂V/∂q_i| over the joints, ∂V/∂q_i by central differences of the potential
/// energy V(q) = −Σ m_k gᵀ p_k (N·m).
fn gravity_vs_potential_gradient(model: &RobotModel, q: &[f64]) -> f64 {
    let mut data = RobotData::<f64>::new(model);
    let mut potential = |q: &[f64]| {
        forward_kinematics(model, &mut data, q);
        potential_energy_at_kinematics(model, &data)
    };
    let h = 1e-6;
    let gradient: Vec<f64> = (0..q.len())
        .map(|i| {
            let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
            qp[i] += h;
            qm[i] -= h;
            (potential(&qp) - potential(&qm)) / (2.0 * h)
        })
        .collect();
    forward_kinematics_and_gravity(model, &mut data, q);
    (0..q.len())
        .map(|i| (data.tau[i] - gradient[i]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_gravity_torque_is_the_gradient_of_the_potential_energy() {
    let mut rng = SplitMix64::new(12);
    for model in models() {
        let scale = model.total_mass() * model.gravity.norm();
        for _ in 0..10 {
            let q = rng.vector(model.dof(), -2.5, 2.5);
            let error = gravity_vs_potential_gradient(&model, &q);
            assert!(
                error < 1e-7 * (1.0 + scale),
                "{}: G against ∂V/∂q differs by {error} N·m at {q:?}",
                model.name
            );
        }
    }
}

#[test]
fn the_planar_slave_carries_the_motors_rotor_inertia_on_the_diagonal() {
    let slave = paper_slave();
    let mut bare = slave.clone();
    for joint in &mut bare.joints {
        joint.armature = 0.0;
    }
    let q = [0.3, -0.7, 1.1];
    let mut with = RobotData::<f64>::new(&slave);
    let mut without = RobotData::<f64>::new(&bare);
    mass_matrix(&slave, &mut with, &q);
    mass_matrix(&bare, &mut without, &q);
    let diff = &with.mass_matrix - &without.mass_matrix;
    for i in 0..3 {
        for j in 0..3 {
            let expected = if i == j { 3.8e-7 * 66.9 * 66.9 } else { 0.0 };
            assert!((diff[(i, j)] - expected).abs() < 1e-15);
        }
        assert!((diff[(i, i)] - 0.0017).abs() < 1e-5);
    }
}

#[test]
fn lifted_kinematics_equal_dual_number_forward_kinematics() {
    use telesync_core::kinematics::lift_kinematics;
    use telesync_core::scalar::{seeded, Dual};
    for model in models() {
        let n = model.dof();
        let mut rng = SplitMix64::new(8);
        let q = rng.vector(n, -2.0, 2.0);
        let directions: Vec<Vec<f64>> = (0..4).map(|_| rng.vector(n, -1.0, 1.0)).collect();
        let qd: Vec<Dual<4>> = (0..n)
            .map(|i| {
                seeded(
                    q[i],
                    [
                        directions[0][i],
                        directions[1][i],
                        directions[2][i],
                        directions[3][i],
                    ],
                )
            })
            .collect();
        let mut by_dual = RobotData::<Dual<4>>::new(&model);
        forward_kinematics(&model, &mut by_dual, &qd);
        let mut data = RobotData::<f64>::new(&model);
        forward_kinematics(&model, &mut data, &q);
        let mut lifted = RobotData::<Dual<4>>::new(&model);
        lift_kinematics(
            &model,
            &data,
            |k, i| directions[k][i],
            telesync_core::kinematics::Lift::Full,
            &mut lifted,
        );
        let close = |a: &Dual<4>, b: &Dual<4>| {
            (a.re - b.re).abs() < 1e-12
                && a.eps.iter().zip(&b.eps).all(|(x, y)| (x - y).abs() < 1e-12)
        };
        for i in 0..n {
            for k in 0..3 {
                assert!(
                    close(&lifted.position[i][k], &by_dual.position[i][k]),
                    "{}: position {i}",
                    model.name
                );
                assert!(
                    close(&lifted.com[i][k], &by_dual.com[i][k]),
                    "{}: com {i}",
                    model.name
                );
                assert!(
                    close(&lifted.axis[i][k], &by_dual.axis[i][k]),
                    "{}: axis {i}",
                    model.name
                );
                assert!(
                    close(&lifted.link_end[i][k], &by_dual.link_end[i][k]),
                    "{}: link end {i}",
                    model.name
                );
                assert!(
                    close(&lifted.link_start[i][k], &by_dual.link_start[i][k]),
                    "{}: link start {i}",
                    model.name
                );
            }
            for e in 0..9 {
                assert!(
                    close(&lifted.rotation[i][e], &by_dual.rotation[i][e]),
                    "{}: rotation {i}",
                    model.name
                );
            }
        }
        for e in 0..9 {
            assert!(close(&lifted.tool_rotation[e], &by_dual.tool_rotation[e]));
        }
    }
}

#[test]
fn body_frame_and_world_frame_newton_euler_agree() {
    use telesync_core::dynamics::rnea;
    for model in models() {
        let n = model.dof();
        let mut rng = SplitMix64::new(10);
        let mut world = RobotData::<f64>::new(&model);
        let mut body = RobotData::<f64>::new(&model);
        for _ in 0..20 {
            let (q, v, a) = (
                rng.vector(n, -2.0, 2.0),
                rng.vector(n, -2.0, 2.0),
                rng.vector(n, -3.0, 3.0),
            );
            for gravity in [true, false] {
                forward_kinematics(&model, &mut world, &q);
                rnea_at_kinematics(&model, &mut world, &v, &a, gravity);
                rnea(&model, &mut body, &q, &v, &a, gravity);
                for i in 0..n {
                    assert!(
                        (world.tau[i] - body.tau[i]).abs() < 1e-10 * (1.0 + world.tau[i].abs()),
                        "{}: τ{i} {} vs {}",
                        model.name,
                        world.tau[i],
                        body.tau[i]
                    );
                }
            }
        }
    }
}

/// The articulated-body algorithm solves the same equation of motion as the mass matrix, the
/// bias and the Cholesky solve: M(q) q̈ + C q̇ + B q̇ + G = τ gives one q̈, and its derivatives
/// along q, q̇ and τ (dual numbers through both) agree too.
#[test]
fn the_articulated_body_algorithm_gives_the_mass_matrix_accelerations() {
    use telesync_core::dynamics::{articulated_body_forward_dynamics, forward_dynamics};
    use telesync_core::scalar::{derivative, seeded, Dual};
    for model in models()
        .into_iter()
        .chain([telesync_core::robots::uniform_chain(9)])
    {
        let n = model.dof();
        let mut rng = SplitMix64::new(11);
        let (mut crba, mut aba) = (RobotData::<f64>::new(&model), RobotData::<f64>::new(&model));
        let (mut crba_d, mut aba_d) = (
            RobotData::<Dual<3>>::new(&model),
            RobotData::<Dual<3>>::new(&model),
        );
        for _ in 0..20 {
            let q = rng.vector(n, -2.0, 2.0);
            let v = rng.vector(n, -3.0, 3.0);
            let tau = rng.vector(n, -5.0, 5.0);
            forward_dynamics(&model, &mut crba, &q, &v, &tau).unwrap();
            articulated_body_forward_dynamics(&model, &mut aba, &q, &v, &tau).unwrap();
            let scale = crba.qdd.amax().max(1.0);
            let err = (&crba.qdd - &aba.qdd).amax() / scale;
            assert!(err < 1e-12, "{}: |Δq̈| / |q̈| = {err:e}", model.name);
            // One direction each along q, q̇ and τ.
            let dir = rng.vector(3 * n, -1.0, 1.0);
            let lift = |x: &[f64], k: usize| -> Vec<Dual<3>> {
                (0..n)
                    .map(|i| {
                        let mut e = [0.0; 3];
                        e[k] = dir[k * n + i];
                        seeded(x[i], e)
                    })
                    .collect()
            };
            let (qd, vd, td) = (lift(&q, 0), lift(&v, 1), lift(&tau, 2));
            forward_dynamics(&model, &mut crba_d, &qd, &vd, &td).unwrap();
            articulated_body_forward_dynamics(&model, &mut aba_d, &qd, &vd, &td).unwrap();
            for i in 0..n {
                for k in 0..3 {
                    let (a, b) = (derivative(&crba_d.qdd[i], k), derivative(&aba_d.qdd[i], k));
                    let scale = a.abs().max(scale);
                    assert!(
                        (a - b).abs() < 1e-11 * scale,
                        "{}: ∂q̈_{i} along direction {k}: {a} vs {b}",
                        model.name
                    );
                }
            }
        }
    }
}

/// A chain whose mass matrix is singular (a massless last body on a revolute joint without rotor
/// inertia) is refused by the articulated-body algorithm, naming the joint.
#[test]
fn the_articulated_body_algorithm_refuses_a_singular_chain() {
    use telesync_core::dynamics::articulated_body_forward_dynamics;
    let mut model = paper_slave();
    let last = model.dof() - 1;
    model.joints[last].body = Inertial::massless();
    model.joints[last].armature = 0.0;
    let mut data = RobotData::<f64>::new(&model);
    let zeros = vec![0.0; model.dof()];
    match articulated_body_forward_dynamics(&model, &mut data, &zeros, &zeros, &zeros) {
        Err(telesync_core::ModelError::NotPositiveDefinite { index, .. }) => {
            assert_eq!(index, last)
        }
        other => panic!("{other:?}"),
    }
}
