//! Robot descriptions as people write them load: massless frames, point masses, and everything
//! that is not dynamics; what has no forward dynamics is refused naming the joint.

mod common;

use std::path::Path;

use common::{chain, dynamics_difference, refused};
use nalgebra::{Matrix3, Vector3};
use telesync_core::dynamics::mass_matrix;
use telesync_core::verify::mass_matrix_vs_inverse_dynamics;
use telesync_core::{RobotData, RobotModel};
use telesync_urdf::{load_str, LoadOptions, Urdf};

const UR: &str = include_str!("data/ur_style.urdf");

fn load(text: &str, tool: &str) -> RobotModel {
    load_str(text, Path::new("ur.urdf"), &LoadOptions::tool(tool)).unwrap()
}

/// 1-based line of the first occurrence of `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle} not in the text"));
    text[..at].matches('\n').count() + 1
}

/// `text` without the part between `<!--MARK-->` and `<!--/MARK-->`.
fn without(text: &str, mark: &str) -> String {
    let (open, close) = (format!("<!--{mark}-->"), format!("<!--/{mark}-->"));
    let start = text.find(&open).unwrap();
    let end = text.find(&close).unwrap() + close.len();
    format!("{}{}", &text[..start], &text[end..])
}

/// The arm without its massless frames: the mid-arm frame folded into the elbow joint's
/// origin by hand, the tool frames and the world root removed.
fn arm_without_frames() -> String {
    let mid = without(UR, "MID")
        .replace(
            r#"<parent link="elbow_frame"/>"#,
            r#"<parent link="upper_arm_link"/>"#,
        )
        .replace(
            r#"<origin xyz="0 0 0.425" rpy="0 0 0"/>"#,
            r#"<origin xyz="0 -0.1197 0.425" rpy="0 0 0"/>"#,
        );
    let text = without(&mid, "EE");
    let world = text.find("  <link name=\"world\"/>").unwrap();
    let after_world_joint = text.find("<link name=\"base_link\">").unwrap();
    format!("{}  {}", &text[..world], &text[after_world_joint..])
}

#[test]
fn a_ur_style_arm_moves_as_the_same_arm_without_its_massless_frames() {
    let reference = load(&arm_without_frames(), "wrist_3_link");
    assert_eq!(reference.base, "base_link");
    for tool in ["ee_link", "tool0"] {
        let arm = load(UR, tool);
        assert_eq!((arm.dof(), arm.base.as_str()), (6, "world"));
        let difference = dynamics_difference(&arm, &reference, 25, 1);
        assert!(difference < 1e-12, "{tool}: {difference:e}");
        assert_eq!(arm.total_mass(), reference.total_mass());
    }
    // The tool frame stands where the fixed joint puts it.
    let ee = load(UR, "ee_link");
    let offset = ee.tool_offset.translation.vector;
    assert!(
        (offset - Vector3::new(0.0, 0.0823, 0.0)).norm() < 1e-15,
        "{offset}"
    );
}

#[test]
fn a_massless_link_with_a_tensor_is_a_frame_and_says_so() {
    let loaded = chain(UR, "ur.urdf", "tool0").unwrap();
    let dropped: Vec<String> = loaded
        .warnings
        .iter()
        .map(|w| w.to_string())
        .filter(|w| w.contains("tool0"))
        .collect();
    let line = line_of(UR, "<link name=\"tool0\">");
    assert_eq!(
        dropped,
        [format!("ur.urdf:{line}: link `tool0` has mass 0 kg: loaded as a frame, its inertia tensor dropped (rotational inertia needs mass)")]
    );
    // Off the chain, the warning is not this chain's.
    let ee = chain(UR, "ur.urdf", "ee_link").unwrap();
    assert!(ee.warnings.iter().all(|w| !w.message.contains("tool0")));
}

/// Removes every `<tag …>…</tag>` and `<tag …/>` (not nested in itself).
fn strip(text: &str, tag: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    let open = format!("<{tag}");
    while let Some(start) = rest.find(&open) {
        let after = &rest[start + open.len()..];
        if !after.starts_with([' ', '>', '/']) {
            out.push_str(&rest[..start + open.len()]);
            rest = after;
            continue;
        }
        out.push_str(&rest[..start]);
        let head_end = after.find('>').unwrap();
        rest = if after[..head_end].ends_with('/') {
            &after[head_end + 1..]
        } else {
            let close = format!("</{tag}>");
            &after[after.find(&close).unwrap() + close.len()..]
        };
    }
    out + rest
}

#[test]
fn materials_textures_meshes_and_simulator_tags_change_nothing() {
    let mut bare = UR.to_string();
    for tag in [
        "visual",
        "collision",
        "material",
        "gazebo",
        "transmission",
        "calibration",
        "safety_controller",
    ] {
        bare = strip(&bare, tag);
    }
    assert!(!bare.contains("<texture") && !bare.contains("<mesh"));
    let (full, reference) = (load(UR, "ee_link"), load(&bare, "ee_link"));
    assert_eq!(dynamics_difference(&full, &reference, 10, 2), 0.0);
    let urdf = Urdf::parse(UR, Path::new("ur.urdf")).unwrap();
    let mut ignored: Vec<&str> = urdf.ignored.iter().map(|i| i.element.as_str()).collect();
    ignored.sort();
    ignored.dedup();
    assert_eq!(
        ignored,
        [
            "calibration",
            "collision",
            "gazebo",
            "material",
            "safety_controller",
            "transmission",
            "visual"
        ]
    );
    let material = urdf
        .ignored
        .iter()
        .find(|i| i.element == "material")
        .unwrap();
    assert_eq!(
        material.line as usize,
        line_of(UR, "<material name=\"grey\">")
    );
}

/// A 0.1 kg point mass (a force sensor) welded 0.05 m along z of `wrist_3_link`.
fn with_point_mass(text: &str) -> String {
    text.replace(
        "  <link name=\"base\"/>",
        r#"  <link name="base"/>
  <joint name="ft_joint" type="fixed"><parent link="wrist_3_link"/><child link="ft_sensor"/><origin xyz="0 0 0.05"/></joint>
  <link name="ft_sensor"><inertial><mass value="0.1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>"#,
    )
}

#[test]
fn a_point_mass_with_a_zero_tensor_loads_as_its_parallel_axis_composite() {
    let with_sensor = load(&with_point_mass(UR), "ft_sensor");
    // By hand: wrist_3 (0.1879 kg, com at its origin) and 0.1 kg at z = 0.05 m. Composite mass
    // 0.2879 kg at z_c = 0.1 × 0.05 / 0.2879; about z_c, each body adds m d² to I_xx and I_yy.
    let (m1, m2, z2) = (0.1879, 0.1, 0.05);
    let zc = m2 * z2 / (m1 + m2);
    let shift = m1 * zc * zc + m2 * (z2 - zc) * (z2 - zc);
    let (ixx, izz) = (0.0171364731454 + shift, 0.033822);
    let body = &with_sensor.joints[5].body;
    assert!((body.mass - (m1 + m2)).abs() < 1e-15);
    assert!((body.com - Vector3::new(0.0, 0.0, zc)).norm() < 1e-15);
    let expected = Matrix3::from_diagonal(&Vector3::new(ixx, ixx, izz));
    assert!(
        (body.inertia - expected).abs().max() < 1e-15,
        "{}",
        body.inertia
    );
    // The same arm with the composite written into wrist_3's <inertial>.
    let composite = UR.replace(
        r#"<inertial><mass value="0.1879"/><origin xyz="0 0 0" rpy="0 0 0"/>
      <inertia ixx="0.0171364731454" ixy="0" ixz="0" iyy="0.0171364731454" iyz="0" izz="0.033822"/></inertial>"#,
        &format!(
            r#"<inertial><mass value="{:?}"/><origin xyz="0 0 {zc:?}"/><inertia ixx="{ixx:?}" ixy="0" ixz="0" iyy="{ixx:?}" iyz="0" izz="{izz:?}"/></inertial>"#,
            m1 + m2
        ),
    );
    let reference = load(&composite, "wrist_3_link");
    let difference = dynamics_difference(&with_sensor, &reference, 25, 3);
    assert!(difference < 1e-12, "{difference:e}");
}

/// `text` with one more revolute joint `tip_joint` about z after `wrist_3_link`, carrying the
/// link `tip` (whose body is `inertial`), placed 0.1 m along x.
fn with_tip(text: &str, inertial: &str) -> String {
    text.replace(
        "  <link name=\"base\"/>",
        &format!(
            r#"  <link name="base"/>
  <joint name="tip_joint" type="revolute"><parent link="wrist_3_link"/><child link="tip"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>
  <link name="tip">{inertial}</link>"#
        ),
    )
}

#[test]
fn a_point_mass_off_the_last_axis_gives_that_joint_m_d_squared() {
    let point = r#"<inertial><origin xyz="0.03 0.04 0"/><mass value="0.1"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#;
    let arm = load(&with_tip(UR, point), "tip");
    let mut data = RobotData::<f64>::new(&arm);
    mass_matrix(&arm, &mut data, &[0.3, -0.5, 1.0, 0.2, -0.7, 0.4, 0.9]);
    let m_dd = 0.1 * (0.03f64.powi(2) + 0.04f64.powi(2));
    assert!((data.mass_matrix[(6, 6)] - m_dd).abs() < 1e-15);
    assert!(mass_matrix_vs_inverse_dynamics(&arm, &[0.1; 7]) < 1e-12);
}

#[test]
fn a_chain_ending_in_a_joint_that_moves_only_a_frame_has_no_forward_dynamics() {
    let text = with_tip(UR, "");
    let line = line_of(&text, "<joint name=\"tip_joint\"");
    let message = refused(load_str(
        &text,
        Path::new("ur.urdf"),
        &LoadOptions::tool("tip"),
    ));
    assert!(
        message.starts_with(&format!(
            "ur.urdf:{line}: joint `tip_joint` moves no inertia"
        )),
        "{message}"
    );
    assert!(!message.contains("pivot"), "{message}");
    // Kinematics and the mass matrix are still there, with a zero last row.
    let loaded = chain(&text, "ur.urdf", "tip").unwrap();
    assert!(loaded.check_dynamics().is_err());
    let mut data = RobotData::<f64>::new(&loaded.model);
    mass_matrix(&loaded.model, &mut data, &[0.2; 7]);
    assert!(data.mass_matrix.row(6).iter().all(|&m| m == 0.0));
    // The same on the axis: a point mass the joint turns in place moves no inertia either.
    let on_axis = r#"<inertial><mass value="0.3"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>"#;
    let message = refused(load_str(
        &with_tip(UR, on_axis),
        Path::new("ur.urdf"),
        &LoadOptions::tool("tip"),
    ));
    assert!(
        message.contains("joint `tip_joint` moves no inertia"),
        "{message}"
    );
    // A rotor behind the joint gives it inertia: the chain has dynamics again.
    let rotor = text.replace(
        "</robot>",
        r#"<transmission name="t"><joint name="tip_joint"/><actuator name="m"><drake:rotor_inertia value="1e-5"/><drake:gear_ratio value="10"/></actuator></transmission></robot>"#,
    ).replace("<robot name=\"ur_style\">", "<robot name=\"ur_style\" xmlns:drake=\"http://drake.mit.edu\">");
    let arm = load(&rotor, "tip");
    assert!((arm.joints[6].armature - 1e-3).abs() < 1e-18);
}

#[test]
fn two_joints_that_move_the_same_inertia_are_named() {
    // Two coaxial joints carrying only the last body: M = [[I, I], [I, I]], singular everywhere.
    let text = r#"<robot name="twin">
  <link name="base"/><link name="between"/>
  <link name="rotor"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
  <joint name="first" type="continuous"><parent link="base"/><child link="between"/><axis xyz="0 0 1"/></joint>
  <joint name="second" type="continuous"><parent link="between"/><child link="rotor"/><axis xyz="0 0 1"/></joint>
</robot>"#;
    let message = refused(load_str(
        text,
        Path::new("twin.urdf"),
        &LoadOptions::tool("rotor"),
    ));
    assert!(
        message.starts_with("twin.urdf:5: joint `second` moves no inertia that the joints before it do not already move"),
        "{message}"
    );
}

#[test]
fn massless_links_between_moving_joints_load_when_the_joints_still_move_inertia() {
    // A two-axis wrist with a massless knuckle between its joints.
    let text = r#"<robot name="knuckle">
  <link name="base"/><link name="knuckle"><inertial><mass value="0"/></inertial></link>
  <link name="hand"><inertial><origin xyz="0 0 0.1"/><mass value="0.8"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="knuckle"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
  <joint name="pitch" type="revolute"><parent link="knuckle"/><child link="hand"/><origin xyz="0 0 0.05"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
</robot>"#;
    let wrist = load_str(text, Path::new("knuckle.urdf"), &LoadOptions::tool("hand")).unwrap();
    assert_eq!(wrist.joints[0].body.mass, 0.0);
    // Pitch moves the hand about its joint: I_yy + m d² with d = 0.1 m.
    let mut data = RobotData::<f64>::new(&wrist);
    mass_matrix(&wrist, &mut data, &[0.4, 0.0]);
    assert!((data.mass_matrix[(1, 1)] - (0.002 + 0.8 * 0.01)).abs() < 1e-15);
    assert!(mass_matrix_vs_inverse_dynamics(&wrist, &[0.4, 0.7]) < 1e-12);
}

#[test]
fn a_mimic_joint_on_the_chain_is_refused_naming_it() {
    let finger = |mimic_on: &str| {
        UR.replace(
            "  <link name=\"base\"/>",
            &format!(
                r#"  <link name="base"/>
  <joint name="finger_joint" type="prismatic"><parent link="wrist_3_link"/><child link="finger"/><axis xyz="1 0 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.1"/></joint>
  <link name="finger"><inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>
  <joint name="finger_2_joint" type="prismatic"><parent link="wrist_3_link"/><child link="finger_2"/><axis xyz="-1 0 0"/><limit lower="0" upper="0.04" effort="20" velocity="0.1"/><mimic joint="{mimic_on}"/></joint>
  <link name="finger_2"><inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>"#
            ),
        )
    };
    let text = finger("finger_joint");
    let line = line_of(&text, "<mimic");
    let message = refused(load_str(
        &text,
        Path::new("ur.urdf"),
        &LoadOptions::tool("finger_2"),
    ));
    assert_eq!(
        message,
        format!("ur.urdf:{line}: joint `finger_2_joint` mimics `finger_joint`: coupled (mimic) joints are not supported on a chain; end the chain before it or make it fixed")
    );
    // The other finger and the arm do not go through the mimic joint.
    assert_eq!(load(&text, "finger").dof(), 7);
    assert_eq!(load(&text, "ee_link").dof(), 6);
}

#[test]
fn a_tensor_that_breaks_the_triangle_inequality_is_refused_at_its_line() {
    let text = UR.replace(
        r#"ixx="0.049443313556" ixy="0" ixz="0" iyy="0.049443313556" iyz="0" izz="0.004095""#,
        r#"ixx="0.2" ixy="0" ixz="0" iyy="0.049443313556" iyz="0" izz="0.004095""#,
    );
    let line = line_of(&text, r#"ixx="0.2""#);
    let message = refused(load_str(
        &text,
        Path::new("ur.urdf"),
        &LoadOptions::tool("ee_link"),
    ));
    assert!(
        message.starts_with(&format!(
            "ur.urdf:{line}: link `forearm_link` has principal moments of inertia"
        )),
        "{message}"
    );
    assert!(message.contains("triangle inequality"), "{message}");
    // A chain that does not use the forearm still loads.
    assert_eq!(load(&text, "shoulder_link").dof(), 1);
}

#[test]
fn continuous_joints_have_no_position_limits_but_keep_effort_and_damping() {
    let arm = load(UR, "ee_link");
    let wrist = &arm.joints[5];
    assert_eq!(wrist.name, "wrist_3_joint");
    assert_eq!(
        (wrist.limits.lower, wrist.limits.upper),
        (f64::NEG_INFINITY, f64::INFINITY)
    );
    assert_eq!((wrist.limits.effort, wrist.limits.velocity), (28.0, 3.2));
    assert_eq!(wrist.damping, 0.1);
    // Coulomb friction is reported, not modelled.
    let loaded = chain(UR, "ur.urdf", "ee_link").unwrap();
    assert!(loaded.warnings.iter().any(|w| w
        .message
        .contains("joint `wrist_3_joint`: Coulomb friction 0.3 is not modelled")));
    // The ROS transmission has no rotor inertia: nothing on the diagonal.
    assert_eq!(arm.joints[0].armature, 0.0);
}
