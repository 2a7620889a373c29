//! `telesync urdf` shows what telesync reads in a URDF; `telesync model` names the tools it
//! offers and prints what it can of a chain without forward dynamics.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn telesync(args: &[&str], file: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_telesync"))
        .arg(args[0])
        .arg(file)
        .args(&args[1..])
        .output()
        .unwrap()
}

fn ur_style() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../telesync-urdf/tests/data/ur_style.urdf")
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// A temporary copy of the UR-style arm with one more joint at the wrist that carries only a
/// frame (no mass, no rotor inertia).
fn arm_ending_in_a_massless_joint() -> PathBuf {
    let text = std::fs::read_to_string(ur_style()).unwrap().replace(
        "  <link name=\"base\"/>",
        r#"  <link name="base"/>
  <joint name="tip_joint" type="revolute"><parent link="wrist_3_link"/><child link="tip"/><origin xyz="0.1 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>
  <link name="tip"/>"#,
    );
    let path = std::env::temp_dir().join(format!("telesync-tip-{}.urdf", std::process::id()));
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn the_urdf_command_lists_chains_limits_and_what_it_ignored() {
    let output = telesync(&["urdf"], &ur_style());
    assert!(output.status.success(), "{}", stderr(&output));
    let text = stdout(&output);
    for expected in [
        "robot `ur_style`",
        "world → ee_link: 6 moving joints, 16.9939 kg moved",
        "world → tool0: 6 moving joints",
        "wrist_3_joint (continuous) → wrist_3_link  0.1879 kg",
        "forward dynamics: yes",
        "frames fixed to their root: base",
        "<material> ×1 (first at line 6): appearance",
        "<gazebo> ×2 (first at line 108): simulator settings",
        "ur_style.urdf:97: link `tool0` has mass 0 kg",
    ] {
        assert!(
            text.contains(expected),
            "`{expected}` missing from:\n{text}"
        );
    }
}

#[test]
fn the_urdf_command_speaks_json_for_tools() {
    let output = telesync(&["urdf", "--json"], &ur_style());
    assert!(output.status.success(), "{}", stderr(&output));
    let json: Value = serde_json::from_slice(&output.stdout).unwrap();
    let chains = json["chains"].as_array().unwrap();
    let tools: Vec<&str> = chains.iter().map(|c| c["tool"].as_str().unwrap()).collect();
    assert_eq!(tools, ["ee_link", "tool0"]);
    for chain in chains {
        assert_eq!(chain["moving_joints"], 6);
        assert_eq!(chain["forward_dynamics"], true);
        let mass = chain["moving_mass_kg"].as_f64().unwrap();
        assert!((mass - (3.7 + 8.393 + 2.275 + 1.219 + 1.219 + 0.1879)).abs() < 1e-12);
        let wrist = &chain["joints"][5];
        assert_eq!(wrist["type"], "continuous");
        assert!(wrist.get("lower").is_none() && wrist.get("upper").is_none());
        assert_eq!(wrist["effort"], 28.0);
        // The shoulder's limits as the file writes them ("-6.2831853", "3.15").
        let shoulder = &chain["joints"][0];
        assert_eq!(shoulder["upper"], "6.2831853".parse::<f64>().unwrap());
        assert_eq!(shoulder["velocity"], 3.15);
    }
    assert_eq!(json["fixed_frames"], serde_json::json!(["base"]));
    assert_eq!(json["links"].as_array().unwrap().len(), 12);
    let ignored = json["ignored"].as_array().unwrap();
    assert!(ignored
        .iter()
        .any(|i| i["element"] == "visual" && i["count"] == 2 && i["first_line"] == 13));
    assert_eq!(json["warnings"].as_array().unwrap().len(), 2);
}

#[test]
fn a_chain_without_forward_dynamics_is_shown_with_the_reason() {
    let file = arm_ending_in_a_massless_joint();
    let output = telesync(&["urdf", "--json"], &file);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: Value = serde_json::from_slice(&output.stdout).unwrap();
    let tip = json["chains"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["tool"] == "tip")
        .unwrap()
        .clone();
    assert_eq!(tip["moving_joints"], 7);
    assert_eq!(tip["forward_dynamics"], false);
    let reason = tip["forward_dynamics_error"].as_str().unwrap();
    assert!(
        reason.contains("joint `tip_joint` moves no inertia"),
        "{reason}"
    );

    // `telesync model` prints the kinematics and the mass matrix, and says why there is no
    // acceleration.
    let output = telesync(&["model", "--tool", "tip", "--q", "0,0,0,0,0,0,0"], &file);
    std::fs::remove_file(&file).ok();
    assert!(!output.status.success());
    let json: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["mass_matrix"].as_array().unwrap().len(), 7);
    assert!(json["mass_matrix"][6]
        .as_array()
        .unwrap()
        .iter()
        .all(|m| m.as_f64().unwrap() == 0.0));
    assert_eq!(json["tool_position"].as_array().unwrap().len(), 3);
    assert!(json.get("acceleration").is_none());
    assert!(json["acceleration_unavailable"]
        .as_str()
        .unwrap()
        .contains("joint `tip_joint` moves no inertia"));
    assert!(
        stderr(&output).contains("no acceleration for this chain"),
        "{}",
        stderr(&output)
    );
}

#[test]
fn the_model_command_without_a_tool_names_the_tools() {
    let output = telesync(&["model", "--q", "0"], &ur_style());
    assert!(!output.status.success());
    let message = stderr(&output);
    assert!(
        message.contains("--tool is required; the chains of"),
        "{message}"
    );
    assert!(
        message.contains("  ee_link (from world, 6 moving joints)"),
        "{message}"
    );
    assert!(
        message.contains("  tool0 (from world, 6 moving joints)"),
        "{message}"
    );
}

#[test]
fn the_model_command_prints_the_ur_style_arm_with_its_acceleration() {
    let output = telesync(
        &["model", "--tool", "ee_link", "--q", "0,-1,1,0,0.5,0"],
        &ur_style(),
    );
    assert!(output.status.success(), "{}", stderr(&output));
    let json: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["acceleration"].as_array().unwrap().len(), 6);
    assert!(stderr(&output).contains("warning:") && stderr(&output).contains("Coulomb friction"));
}

#[test]
fn a_bad_urdf_names_its_file_and_line() {
    let path = std::env::temp_dir().join(format!("telesync-bad-{}.urdf", std::process::id()));
    let text = std::fs::read_to_string(ur_style())
        .unwrap()
        .replace(r#"<mass value="3.7"/>"#, r#"<mass value="-3.7"/>"#);
    std::fs::write(&path, text).unwrap();
    let output = telesync(&["urdf"], &path);
    let model = telesync(&["model", "--tool", "ee_link", "--q", "0,0,0,0,0,0"], &path);
    std::fs::remove_file(&path).ok();
    // The file parses; the chains through the shoulder cannot be built, and say why.
    assert!(output.status.success());
    assert!(stdout(&output).contains("world → ee_link: not loadable:"));
    assert!(stdout(&output).contains(".urdf:29: link `shoulder_link` has mass -3.7 kg"));
    assert!(!model.status.success());
    assert!(stderr(&model).contains(
        ".urdf:29: link `shoulder_link` has mass -3.7 kg; a mass must be finite and ≥ 0"
    ));
    let missing = telesync(&["urdf"], Path::new("/nonexistent/robot.urdf"));
    assert!(!missing.status.success());
    assert!(stderr(&missing).contains("/nonexistent/robot.urdf: cannot read the file"));
}
