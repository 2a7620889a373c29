//! The planar articulated-body kernel on the stack ([`PlanarArticulatedBody`], the simulated
//! plant's) gives the q̈ of the articulated-body algorithm on `RobotData` that it replaces, to the
//! last bit (from q, or from the sines and cosines the kinematics leave), on random planar
//! chains (joint frames shifted, turned and with either axis sign; friction, rotor inertia and
//! gravity in the plane and out of it), fails where that one fails, and is made only for planar
//! chains of its size.

use nalgebra::{Isometry3, Vector3};
use proptest::prelude::*;
use telesync_core::dynamics::planar_chain::{PlanarArticulatedBody, PlanarMassMatrixAndBias};
use telesync_core::dynamics::{articulated_body_forward_dynamics, forward_dynamics_at_kinematics};
use telesync_core::kinematics::forward_kinematics;
use telesync_core::robots::paper_slave;
use telesync_core::{Inertial, ModelError, RobotData, RobotModel};

#[path = "common/random_planar.rs"]
mod random_planar;
use random_planar::{link, Link};

/// A random chain of `links` with its tool 0.1 m along the last body's x, under `gravity`.
fn chain_of(links: &[Link], gravity: [f64; 3]) -> RobotModel {
    random_planar::chain_of(links, Isometry3::translation(0.1, 0.0, 0.0), gravity)
}

/// q̈ by the articulated-body algorithm on `RobotData`.
fn on_robot_data(model: &RobotModel, q: &[f64], v: &[f64], tau: &[f64]) -> Vec<f64> {
    let mut data = RobotData::new(model);
    articulated_body_forward_dynamics(model, &mut data, q, v, tau).unwrap();
    data.qdd.as_slice().to_vec()
}

/// The stack kernel of N joints against the kernel on `RobotData` at (q, v, τ).
fn assert_same_qdd<const N: usize>(model: &RobotModel, q: [f64; N], v: [f64; N], tau: [f64; N]) {
    assert!(model.is_planar());
    let kernel = PlanarArticulatedBody::<N>::of(model).expect("a planar chain of N joints");
    let ours = kernel.forward_dynamics(&q, &v, &tau).unwrap();
    let theirs = on_robot_data(model, &q, &v, &tau);
    assert_eq!(ours.as_slice(), theirs, "q̈ at q {q:?}, v {v:?}, τ {tau:?}");
    // At the sines and cosines the kinematics leave.
    let mut data = RobotData::new(model);
    forward_kinematics(model, &mut data, &q);
    let sin_cos = data.sin_cos.as_slice().try_into().unwrap();
    let at_kinematics = kernel.forward_dynamics_at(&sin_cos, &v, &tau).unwrap();
    assert_eq!(at_kinematics, ours, "q̈ at the kinematics' sin q, cos q");
}

fn state<const N: usize>() -> impl Strategy<Value = ([f64; N], [f64; N], [f64; N])> {
    let vector = |r: f64| prop::array::uniform::<_, N>(-r..r);
    (vector(3.1), vector(2.0), vector(3.0))
}

proptest! {
    #[test]
    fn two_joints_give_the_same_qdd(
        links in prop::collection::vec(link(), 2),
        gravity in prop::array::uniform3(-10.0..10.0f64),
        (q, v, tau) in state::<2>(),
    ) {
        assert_same_qdd(&chain_of(&links, gravity), q, v, tau);
    }

    #[test]
    fn three_joints_give_the_same_qdd(
        links in prop::collection::vec(link(), 3),
        gravity in prop::array::uniform3(-10.0..10.0f64),
        (q, v, tau) in state::<3>(),
    ) {
        assert_same_qdd(&chain_of(&links, gravity), q, v, tau);
    }

    #[test]
    fn four_joints_give_the_same_qdd(
        links in prop::collection::vec(link(), 4),
        gravity in prop::array::uniform3(-10.0..10.0f64),
        (q, v, tau) in state::<4>(),
    ) {
        assert_same_qdd(&chain_of(&links, gravity), q, v, tau);
    }

    #[test]
    fn the_papers_slave_gives_the_same_qdd((q, v, tau) in state::<3>()) {
        assert_same_qdd(&paper_slave(), q, v, tau);
    }
}

#[test]
fn a_chain_with_no_inertia_about_a_joint_fails_as_on_robot_data() {
    let mut slave = paper_slave();
    slave.joints[2].body = Inertial {
        mass: 0.0,
        com: Vector3::zeros(),
        inertia: nalgebra::Matrix3::zeros(),
    };
    slave.joints[2].armature = 0.0;
    let kernel = PlanarArticulatedBody::<3>::of(&slave).unwrap();
    let (q, v, tau) = ([0.3, -0.2, 0.1], [0.0; 3], [0.0; 3]);
    let ours = kernel.forward_dynamics(&q, &v, &tau);
    let mut data = RobotData::new(&slave);
    let theirs = articulated_body_forward_dynamics(&slave, &mut data, &q, &v, &tau);
    assert!(
        matches!(ours, Err(ModelError::NotPositiveDefinite { index: 2, .. })),
        "{ours:?}"
    );
    assert_eq!(ours.map(|_| ()), theirs);
}

#[test]
fn the_kernel_is_made_for_planar_chains_of_its_size_only() {
    let slave = paper_slave();
    assert!(PlanarArticulatedBody::<3>::of(&slave).is_some());
    assert!(PlanarArticulatedBody::<2>::of(&slave).is_none());
    assert!(PlanarArticulatedBody::<4>::of(&slave).is_none());
    assert!(PlanarArticulatedBody::<3>::of(&slave.clone().without_planar_kernel()).is_none());
}

/// The stack mass matrix and bias of N joints ([`PlanarMassMatrixAndBias`], the controller's)
/// against those forward dynamics leaves on `RobotData`, at the kinematics' sines and cosines.
fn assert_same_mass_matrix_and_bias<const N: usize>(model: &RobotModel, q: [f64; N], v: [f64; N]) {
    let kernel = PlanarMassMatrixAndBias::<N>::of(model).expect("a planar chain of N joints");
    let mut data = RobotData::new(model);
    forward_kinematics(model, &mut data, &q);
    let sin_cos = data.sin_cos.as_slice().try_into().unwrap();
    let (mut mass_matrix, mut bias) = (vec![f64::NAN; N * N], [f64::NAN; N]);
    kernel.mass_matrix_and_bias(&sin_cos, &v, &mut mass_matrix, &mut bias);
    forward_dynamics_at_kinematics(model, &mut data, &q, &v, &[0.0; N]).unwrap();
    assert_eq!(mass_matrix, data.mass_matrix.as_slice(), "M at q {q:?}");
    assert_eq!(
        bias.as_slice(),
        data.tau.as_slice(),
        "bias at q {q:?}, v {v:?}"
    );
}

proptest! {
    #[test]
    fn the_stack_mass_matrix_and_bias_are_those_on_robot_data(
        links in prop::collection::vec(link(), 7),
        gravity in prop::array::uniform3(-10.0..10.0f64),
        (q, v, _) in state::<7>(),
    ) {
        let model = |n: usize| chain_of(&links[..n], gravity);
        assert_same_mass_matrix_and_bias::<1>(&model(1), [q[0]], [v[0]]);
        assert_same_mass_matrix_and_bias::<2>(&model(2), [q[0], q[1]], [v[0], v[1]]);
        assert_same_mass_matrix_and_bias::<3>(&model(3), [q[0], q[1], q[2]], [v[0], v[1], v[2]]);
        assert_same_mass_matrix_and_bias::<7>(&model(7), q, v);
    }
}

#[test]
fn the_stack_mass_matrix_and_bias_are_made_only_for_planar_chains_of_their_size() {
    assert!(PlanarMassMatrixAndBias::<3>::of(&paper_slave()).is_some());
    assert!(PlanarMassMatrixAndBias::<2>::of(&paper_slave()).is_none());
    assert!(PlanarMassMatrixAndBias::<3>::of(&paper_slave().without_planar_kernel()).is_none());
}
