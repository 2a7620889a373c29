//! The planar kernel: on chains whose joints all turn about parallel axes, the dynamics in planar
//! spatial algebra (3-vectors) are those of the general 6-D algorithms, in f64 and in the
//! derivative parts of dual numbers; what lies out of the plane (offsets along the axes, c_z, the
//! products of inertia with z, gravity along the axes) moves no joint; and only such chains are
//! taken for planar.

use nalgebra::{Isometry3, Matrix3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use telesync_core::dynamics::{
    articulated_body_forward_dynamics, bias_at_kinematics, forward_dynamics_at_kinematics,
    gravity_at_kinematics, mass_matrix_at_kinematics, rnea_from_kinematics,
};
use telesync_core::kinematics::{forward_kinematics, lift_kinematics, Lift};
use telesync_core::robots::{paper_slave, uniform_chain};
use telesync_core::scalar::{seeded, Dual, Real};
use telesync_core::{Joint, JointKind, RobotData, RobotModel};

#[path = "common/random_planar.rs"]
mod random_planar;
use random_planar::{chain_of, inertia, link, Link};

/// The tool frame of the random chains: 0.1 m along the last body's x.
fn tool() -> Isometry3<f64> {
    Isometry3::translation(0.1, 0.0, 0.0)
}

/// A random planar chain of 1-8 links, gravity in and out of its plane, and a state (q, v, a),
/// with τ as a fourth vector.
fn chain_and_state() -> impl Strategy<Value = (Vec<Link>, [f64; 3], [Vec<f64>; 4])> {
    (
        prop::collection::vec(link(), 1..=8),
        prop::array::uniform3(-10.0..10.0f64),
    )
        .prop_flat_map(|(links, gravity)| {
            let n = links.len();
            let vector = move |r: f64| prop::collection::vec(-r..r, n);
            (
                Just(links),
                Just(gravity),
                [vector(3.1), vector(2.0), vector(5.0), vector(3.0)],
            )
        })
}

/// The largest |x|.
fn size(x: &[f64]) -> f64 {
    x.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// |a − b| ≤ 1e-12 × max(the largest |b|, `floor`), entry by entry.
fn assert_close(what: &str, a: &[f64], b: &[f64], floor: f64) {
    let scale = size(b).max(floor);
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-12 * scale,
            "{what}[{i}]: planar {x} against general {y} (scale {scale})"
        );
    }
}

/// Values and the derivative parts of dual numbers, flattened.
fn parts<const N: usize>(x: &[Dual<N>]) -> (Vec<f64>, Vec<f64>) {
    (
        x.iter().map(|d| d.re).collect(),
        x.iter().flat_map(|d| d.eps).collect(),
    )
}

/// The values and the derivative parts of each quantity.
fn split<const N: usize>(x: &[Vec<Dual<N>>]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    x.iter().map(|q| parts(q)).unzip()
}

/// What [`dynamics`] computes, in its order.
const QUANTITIES: [&str; 9] = [
    "inverse dynamics τ",
    "inverse dynamics without gravity",
    "bias C v + B v + G",
    "gravity torque G",
    "mass matrix M",
    "forward dynamics q̈ (M and Cholesky)",
    "its bias",
    "its Cholesky factor",
    "forward dynamics q̈ (articulated body)",
];

/// Inverse dynamics, bias, gravity, mass matrix and both forward dynamics of `model` at (q, v,
/// a, τ), through the public functions, in the order of [`QUANTITIES`].
fn dynamics<T: Real>(model: &RobotModel, data: &mut RobotData<T>, x: &[Vec<T>; 4]) -> Vec<Vec<T>> {
    let [q, v, a, tau] = x;
    let mut out = Vec::new();
    forward_kinematics(model, data, q);
    rnea_from_kinematics(model, data, q, v, a, true);
    out.push(data.tau.as_slice().to_vec());
    rnea_from_kinematics(model, data, q, v, a, false);
    out.push(data.tau.as_slice().to_vec());
    bias_at_kinematics(model, data, v);
    out.push(data.tau.as_slice().to_vec());
    gravity_at_kinematics(model, data);
    out.push(data.tau.as_slice().to_vec());
    mass_matrix_at_kinematics(model, data);
    out.push(data.mass_matrix.as_slice().to_vec());
    forward_dynamics_at_kinematics(model, data, q, v, tau).unwrap();
    out.push(data.qdd.as_slice().to_vec());
    out.push(data.tau.as_slice().to_vec());
    out.push(data.mass_cholesky.lower_triangle().as_slice().to_vec());
    articulated_body_forward_dynamics(model, data, q, v, tau).unwrap();
    out.push(data.qdd.as_slice().to_vec());
    out
}

/// Each quantity of two [`dynamics`] results within 1e-12 of its size ([`assert_close`]);
/// derivative parts within 1e-12 of their size or of the values' (`values`), whichever is larger
/// (a derivative that is zero, as M's along q₁ is, is zero to the values' rounding).
fn assert_same_dynamics(
    what: &str,
    ours: &[Vec<f64>],
    theirs: &[Vec<f64>],
    values: Option<&[Vec<f64>]>,
) {
    for (k, ((name, a), b)) in QUANTITIES.iter().zip(ours).zip(theirs).enumerate() {
        let floor = values.map_or(1e-12, |v| size(&v[k]));
        assert_close(&format!("{what}: {name}"), a, b, floor);
    }
}

/// Seeds each of the four vectors with three random-looking directions.
fn dual_state(x: &[Vec<f64>; 4]) -> [Vec<Dual<3>>; 4] {
    let mut k = 0.0f64;
    x.clone().map(|xs| {
        xs.iter()
            .map(|&xi| {
                k += 1.0;
                seeded(
                    xi,
                    [(0.7 * k).sin(), (1.3 * k).cos(), (0.4 * k + 1.0).sin()],
                )
            })
            .collect()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Every dynamics function gives the general algorithms' numbers to 1e-12 of their size, in
    /// f64 and in the three derivative directions of dual numbers.
    #[test]
    fn the_planar_kernel_equals_the_general_algorithms((links, gravity, x) in chain_and_state()) {
        let planar = chain_of(&links, tool(), gravity);
        prop_assert!(planar.is_planar());
        let general = planar.clone().without_planar_kernel();
        prop_assert!(!general.is_planar());

        let ours = dynamics(&planar, &mut RobotData::new(&planar), &x);
        let theirs = dynamics(&general, &mut RobotData::new(&general), &x);
        assert_same_dynamics("f64", &ours, &theirs, None);

        let xd = dual_state(&x);
        let (ours, d_ours) = split(&dynamics(&planar, &mut RobotData::new(&planar), &xd));
        let (theirs, d_theirs) = split(&dynamics(&general, &mut RobotData::new(&general), &xd));
        assert_same_dynamics("dual values", &ours, &theirs, None);
        assert_same_dynamics("dual derivatives", &d_ours, &d_theirs, Some(&theirs));
    }

    /// The closed loop's way in: the f64 kinematics lifted along the directions of q (not
    /// recomputed in dual numbers), then inverse dynamics.
    #[test]
    fn inverse_dynamics_on_lifted_kinematics_equals_the_general_recursion(
        (links, gravity, x) in chain_and_state()
    ) {
        let planar = chain_of(&links, tool(), gravity);
        let general = planar.clone().without_planar_kernel();
        let xd = dual_state(&x);
        let [q, v, a, _] = &xd;
        let mut tau = Vec::new();
        for model in [&planar, &general] {
            let mut f64_data = RobotData::<f64>::new(model);
            forward_kinematics(model, &mut f64_data, &x[0]);
            let mut data = RobotData::<Dual<3>>::new(model);
            lift_kinematics(model, &f64_data, |k, i| q[i].eps[k], Lift::Jacobian, &mut data);
            rnea_from_kinematics(model, &mut data, q, v, a, true);
            tau.push(parts(data.tau.as_slice()));
        }
        assert_close("τ", &tau[0].0, &tau[1].0, 1e-12);
        assert_close("∂τ", &tau[0].1, &tau[1].1, size(&tau[1].0));
    }

    /// What lies out of the plane moves no joint: the general algorithms on a chain with
    /// offsets along z, c_z, products of inertia I_xz, I_yz and gravity along z give the torques,
    /// mass matrix and accelerations of the chain with all of these zero.
    #[test]
    fn what_lies_out_of_the_plane_moves_no_joint((links, gravity, x) in chain_and_state()) {
        let flat_links: Vec<Link> = links
            .iter()
            .map(|l| {
                let mut flat = l.clone();
                flat.offset[2] = 0.0;
                flat.com[2] = 0.0;
                flat
            })
            .collect();
        let tilted = chain_of(&links, tool(), gravity).without_planar_kernel();
        let mut flat = chain_of(&flat_links, tool(), [gravity[0], gravity[1], 0.0]).without_planar_kernel();
        for (joint, l) in flat.joints.iter_mut().zip(&links) {
            // I_zz kept, the products with z removed.
            let i = inertia(l);
            joint.body.inertia = Matrix3::new(
                i[(0, 0)], i[(0, 1)], 0.0,
                i[(1, 0)], i[(1, 1)], 0.0,
                0.0, 0.0, i[(2, 2)],
            );
        }
        let ours = dynamics(&tilted, &mut RobotData::new(&tilted), &x);
        let theirs = dynamics(&flat, &mut RobotData::new(&flat), &x);
        assert_same_dynamics("out of the plane", &ours, &theirs, None);
        // And the planar kernel, which never reads them, on the tilted chain.
        let planar = chain_of(&links, tool(), gravity);
        let kernel = dynamics(&planar, &mut RobotData::new(&planar), &x);
        assert_same_dynamics("planar kernel", &kernel, &ours, None);
    }
}

fn rotated(joint: &Joint, origin: Isometry3<f64>, axis: Vector3<f64>, kind: JointKind) -> Joint {
    Joint::new(joint.name.clone(), kind, origin, axis, joint.body.clone()).unwrap()
}

fn with_joint(model: &RobotModel, i: usize, joint: Joint) -> RobotModel {
    let mut joints = model.joints.clone();
    joints[i] = joint;
    RobotModel::new(
        "changed",
        "base",
        "tool",
        joints,
        model.tool_offset,
        model.gravity,
    )
    .unwrap()
}

#[test]
fn the_papers_slave_and_uniform_chains_are_planar_and_other_chains_are_not() {
    let slave = paper_slave();
    assert!(slave.is_planar());
    assert!((1..=8).all(|n| uniform_chain(n).is_planar()));
    assert!(slave
        .clone()
        .with_gravity(Vector3::new(1.0, -9.0, 3.0))
        .unwrap()
        .is_planar());
    let second = &slave.joints[1];
    let shift = second.origin.translation;
    let turned = |rpy: [f64; 3]| {
        Isometry3::from_parts(
            shift,
            UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
        )
    };
    let revolute = JointKind::Revolute { continuous: false };
    // Turned about z, with an offset along z: still planar.
    let about_z = rotated(second, turned([0.0, 0.0, 0.8]), -Vector3::z(), revolute);
    assert!(with_joint(&slave, 1, about_z).is_planar());
    let lifted = Isometry3::translation(0.0, -0.2, 0.05);
    assert!(with_joint(&slave, 1, rotated(second, lifted, Vector3::z(), revolute)).is_planar());
    // A rotated origin, a tilted or an x axis, a slide: not planar.
    let not_planar = [
        rotated(second, turned([0.3, 0.0, 0.0]), -Vector3::z(), revolute),
        rotated(second, turned([0.0, 1e-6, 0.0]), -Vector3::z(), revolute),
        rotated(second, turned([0.0, 0.0, 0.0]), Vector3::x(), revolute),
        rotated(
            second,
            turned([0.0, 0.0, 0.0]),
            Vector3::new(1e-6, 0.0, 1.0),
            revolute,
        ),
        rotated(
            second,
            turned([0.0, 0.0, 0.0]),
            Vector3::z(),
            JointKind::Prismatic,
        ),
    ];
    for joint in not_planar {
        let model = with_joint(&slave, 1, joint.clone());
        assert!(!model.is_planar(), "{:?} {:?}", joint.origin, joint.axis);
    }
}

#[test]
fn bodies_friction_and_rotor_inertia_edited_after_the_model_is_built_are_used() {
    // As a scenario scales friction and rotor inertia, and a test empties a body.
    let mut slave = paper_slave();
    slave.joints[0].damping *= 3.0;
    slave.joints[1].armature *= 0.5;
    slave.joints[2].body.mass = 0.7;
    slave.joints[2].body.com = Vector3::new(0.01, -0.04, 0.0);
    let general = slave.clone().without_planar_kernel();
    let x = [
        vec![0.3, -0.8, 1.2],
        vec![0.5, 0.1, -1.0],
        vec![1.0, -2.0, 0.5],
        vec![0.2, 0.1, -0.3],
    ];
    let ours = dynamics(&slave, &mut RobotData::new(&slave), &x);
    let theirs = dynamics(&general, &mut RobotData::new(&general), &x);
    assert_same_dynamics("edited slave", &ours, &theirs, None);
    let original = paper_slave();
    let before = dynamics(&original, &mut RobotData::new(&original), &x);
    assert!(before[0] != ours[0], "the edits change the torques");
}
