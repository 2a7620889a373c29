//! The shipped URDFs load into models that obey physics; bad URDFs get errors naming file and line.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use telesync_core::dynamics::{articulated_body_forward_dynamics, mass_matrix};
use telesync_core::rng::SplitMix64;
use telesync_core::robots::paper_slave;
use telesync_core::verify::*;
use telesync_core::{Kinematics, ModelError, RobotData, RobotModel};
use telesync_urdf::{load_file, load_str, LoadOptions, UrdfError};

fn models_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models")
}

fn slave() -> RobotModel {
    let options = LoadOptions {
        base: Some("base".into()),
        tool: "tool".into(),
        gravity: Vector3::new(0.0, -9.81, 0.0),
    };
    load_file(models_dir().join("slave_planar3.urdf"), &options).unwrap()
}

fn arm7() -> RobotModel {
    load_file(
        models_dir().join("arm7.urdf"),
        &LoadOptions::tool("panda_link8"),
    )
    .unwrap()
}

#[test]
fn the_slave_urdf_is_the_papers_slave() {
    let (from_urdf, built_in) = (slave(), paper_slave());
    assert_eq!(from_urdf.dof(), 3);
    let mut rng = SplitMix64::new(11);
    let (mut a, mut b) = (
        RobotData::<f64>::new(&from_urdf),
        RobotData::<f64>::new(&built_in),
    );
    for _ in 0..10 {
        let q = rng.vector(3, -2.5, 2.5);
        assert!((from_urdf.tool_position(&q) - built_in.tool_position(&q)).norm() < 1e-12);
        mass_matrix(&from_urdf, &mut a, &q);
        mass_matrix(&built_in, &mut b, &q);
        assert!((&a.mass_matrix - &b.mass_matrix).abs().max() < 1e-12);
    }
    for joint in &from_urdf.joints {
        assert!(
            (joint.armature - 3.8e-7 * 66.9 * 66.9).abs() < 1e-15,
            "rotor inertia from the transmission"
        );
        assert_eq!(joint.damping, 0.05);
        assert_eq!((joint.limits.lower, joint.limits.upper), (-2.618, 2.618));
    }
}

#[test]
fn the_slave_urdf_runs_on_the_planar_kernel_as_the_general_algorithms_would() {
    // Its joints all turn about parallel axes: the planar kernel takes it, and gives the
    // accelerations the 6-D articulated-body algorithm gives. The Panda's joints do not.
    let planar = slave();
    assert!(planar.is_planar());
    assert!(!arm7().is_planar());
    let general = slave().without_planar_kernel();
    let mut rng = SplitMix64::new(5);
    let (mut a, mut b) = (
        RobotData::<f64>::new(&planar),
        RobotData::<f64>::new(&general),
    );
    for _ in 0..10 {
        let (q, v, tau) = (
            rng.vector(3, -2.5, 2.5),
            rng.vector(3, -3.0, 3.0),
            rng.vector(3, -2.0, 2.0),
        );
        articulated_body_forward_dynamics(&planar, &mut a, &q, &v, &tau).unwrap();
        articulated_body_forward_dynamics(&general, &mut b, &q, &v, &tau).unwrap();
        let scale = 1.0 + b.qdd.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (x, y) in a.qdd.iter().zip(&b.qdd) {
            assert!((x - y).abs() < 1e-12 * scale, "q̈ {x} against {y}");
        }
    }
}

#[test]
fn arm7_obeys_the_same_physics() {
    let arm = arm7();
    assert_eq!(arm.dof(), 7);
    assert!(
        (arm.total_mass() - 16.06).abs() < 0.1,
        "Panda links weigh {} kg",
        arm.total_mass()
    );
    // The flange stands 0.333 + 0.316 + 0.384 − 0.107 m... at q = 0: straight up, offset by a7.
    let p0 = arm.tool_position(&[0.0; 7]);
    assert!(
        (p0 - Vector3::new(0.088, 0.0, 0.333 + 0.316 + 0.384 - 0.107)).norm() < 1e-9,
        "{p0}"
    );
    let mut rng = SplitMix64::new(12);
    for _ in 0..10 {
        let q = rng.vector(7, -1.5, 1.5);
        let v = rng.vector(7, -1.0, 1.0);
        let tau = rng.vector(7, -5.0, 5.0);
        let (asym, min_eig) = mass_matrix_symmetry_and_min_eigenvalue(&arm, &q);
        assert!(asym < 1e-14 && min_eig > 0.0);
        assert!(mass_matrix_vs_inverse_dynamics(&arm, &q) < 1e-12);
        let (skew, scale) = skew_symmetry_residual(&arm, &q, &v);
        assert!(skew.abs() < 1e-10 * scale.max(1.0));
        assert!(jacobian_vs_finite_differences(&arm, &q, 1e-7) < 1e-6);
        assert!(
            forward_dynamics_derivatives_vs_finite_differences(&arm, &q, &v, &tau, 1e-6) < 1e-5
        );
    }
    let mut frictionless = arm.clone();
    for joint in &mut frictionless.joints {
        joint.damping = 0.0;
    }
    let q0 = rng.vector(7, -1.0, 1.0);
    let v0 = rng.vector(7, -1.0, 1.0);
    let (e0, e1, _) = free_motion_energy(&frictionless, &q0, &v0, 1e-4, 0.5);
    assert!(
        (e1 - e0).abs() < 1e-7 * e0.abs().max(1.0),
        "energy {e0} → {e1}"
    );
    let (e0, e1, rise) = free_motion_energy(&arm, &q0, &v0, 1e-4, 0.5);
    assert!(
        e1 < e0 && rise <= 1e-9,
        "friction dissipates: {e0} → {e1}, rise {rise}"
    );
}

const SMALL: &str = r#"<?xml version="1.0"?>
<robot name="small">
  <link name="base"/>
  <link name="a">
    <inertial><origin xyz="0 0 0.1"/><mass value="MASS"/><inertia ixx="IXX" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="b"><inertial><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="side"/>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="2"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/><origin xyz="0 0 0.2" rpy="0.1 0.2 0.3"/><axis xyz="1 0 0"/><limit lower="-0.1" upper="0.1" effort="50" velocity="1"/></joint>
  <joint name="j_side" type="fixed"><parent link="a"/><child link="side"/></joint>
  <joint name="j3" type="fixed"><parent link="b"/><child link="tip"/><origin xyz="0 0 0.05"/></joint>
</robot>"#;

fn small(mass: &str, ixx: &str) -> String {
    SMALL.replace("MASS", mass).replace("IXX", ixx)
}

fn load(text: &str, tool: &str) -> Result<RobotModel, UrdfError> {
    load_str(text, Path::new("small.urdf"), &LoadOptions::tool(tool))
}

#[test]
fn a_chain_with_prismatic_and_fixed_joints_loads_and_ignores_side_branches() {
    let model = load(&small("1.0", "0.01"), "tip").unwrap();
    assert_eq!(model.dof(), 2);
    assert_eq!(model.base, "base");
    assert!(matches!(
        model.joints[1].kind,
        telesync_core::JointKind::Prismatic
    ));
    assert!((model.joints[1].limits.effort - 50.0).abs() < 1e-12);
    assert!((model.tool_offset.translation.vector.z - 0.05).abs() < 1e-12);
    let (asym, min_eig) = mass_matrix_symmetry_and_min_eigenvalue(&model, &[0.3, 0.05]);
    assert!(asym < 1e-15 && min_eig > 0.0);
}

fn error_text(result: Result<RobotModel, UrdfError>) -> String {
    result.expect_err("the URDF must be rejected").to_string()
}

#[test]
fn malformed_xml_names_the_file_and_line() {
    let text = small("1.0", "0.01").replace("<link name=\"side\"/>", "<link name=\"side\">");
    let message = error_text(load(&text, "tip"));
    assert!(message.starts_with("small.urdf:"), "{message}");
    assert!(message.contains("malformed XML"), "{message}");
}

#[test]
fn a_missing_tool_link_is_named() {
    let message = error_text(load(&small("1.0", "0.01"), "gripper"));
    assert!(
        message.contains("no link named `gripper` (the tool link)"),
        "{message}"
    );
}

#[test]
fn a_tool_on_another_branch_breaks_the_chain() {
    let options = LoadOptions {
        base: Some("b".into()),
        tool: "side".into(),
        gravity: Vector3::zeros(),
    };
    let message = error_text(load_str(
        &small("1.0", "0.01"),
        Path::new("small.urdf"),
        &options,
    ));
    assert!(
        message.contains("no chain from base `b` to tool `side`"),
        "{message}"
    );
    assert!(
        message.starts_with("small.urdf:3:"),
        "line of the link where the walk ends: {message}"
    );
}

#[test]
fn a_link_with_two_parents_is_not_a_chain() {
    let text = small("1.0", "0.01").replace(
        "<joint name=\"j3\"",
        "<joint name=\"again\" type=\"fixed\"><parent link=\"base\"/><child link=\"b\"/></joint>\n  <joint name=\"j3\"",
    );
    let message = error_text(load(&text, "tip"));
    assert!(
        message.contains("child of both `j2` (line 11) and `again`"),
        "{message}"
    );
}

#[test]
fn a_negative_mass_is_rejected_at_its_line() {
    let message = error_text(load(&small("-2", "0.01"), "tip"));
    assert!(message.starts_with("small.urdf:5: link `a`"), "{message}");
    assert!(message.contains("mass -2 kg"), "{message}");
}

#[test]
fn an_inertia_that_is_not_positive_semi_definite_is_rejected() {
    let message = error_text(load(&small("1.0", "-0.01"), "tip"));
    assert!(message.starts_with("small.urdf:5: link `a`"), "{message}");
    assert!(
        message.contains("not symmetric positive semi-definite"),
        "{message}"
    );
}

#[test]
fn non_finite_joint_positions_are_refused() {
    let model = slave();
    let error = model
        .check_joint_vector("q", &[0.0, f64::NAN, 0.0])
        .unwrap_err();
    assert!(
        matches!(
            error,
            ModelError::NonFinite {
                what: "q",
                index: 1,
                ..
            }
        ),
        "{error}"
    );
    assert_eq!(error.to_string(), "q[1] is not finite (NaN)");
}
