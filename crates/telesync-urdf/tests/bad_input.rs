//! Bad URDF input: a clear error naming the file, the line and what was expected; never a
//! panic, an abort or a hang.

mod common;

use std::path::Path;

use common::refused;
use telesync_urdf::{load_file, load_str, LoadOptions, Urdf, MAX_BYTES, MAX_DEPTH};

const SMALL: &str = r#"<?xml version="1.0"?>
<robot name="small">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
  <link name="tip"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/>
    <child link="arm"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="5" velocity="2"/>
  </joint>
  <joint name="flange" type="fixed"><parent link="arm"/><child link="tip"/><origin xyz="0 0 0.3"/></joint>
</robot>"#;

fn load(text: &str) -> String {
    refused(load_str(
        text,
        Path::new("small.urdf"),
        &LoadOptions::tool("tip"),
    ))
}

/// No part of a message is said twice in a row ("X: X").
fn assert_says_it_once(message: &str) {
    let parts: Vec<&str> = message.split(": ").collect();
    for pair in parts.windows(2) {
        assert!(pair[0] != pair[1], "repeated in: {message}");
    }
    for (i, part) in parts.iter().enumerate() {
        for later in &parts[i + 1..] {
            assert!(
                part.len() < 12 || !later.contains(part),
                "`{part}` repeated in: {message}"
            );
        }
    }
}

#[test]
fn the_small_urdf_loads() {
    let model = load_str(SMALL, Path::new("small.urdf"), &LoadOptions::tool("tip")).unwrap();
    assert_eq!(model.dof(), 1);
}

#[test]
fn xml_nested_twenty_thousand_deep_is_refused_with_the_bound() {
    let depth = 20_000;
    let text = SMALL.replace(
        "<link name=\"tip\"/>",
        &format!(
            "<link name=\"tip\">{}{}</link>",
            "<a>".repeat(depth),
            "</a>".repeat(depth)
        ),
    );
    let message = load(&text);
    assert_eq!(
        message,
        format!(
            "small.urdf:7: <a> is nested deeper than {MAX_DEPTH} elements, the bound for a URDF"
        )
    );
    // Just inside the bound, the extra elements are ignored.
    let inside = SMALL.replace(
        "<link name=\"tip\"/>",
        &format!(
            "<link name=\"tip\">{}{}</link>",
            "<a>".repeat(MAX_DEPTH - 2),
            "</a>".repeat(MAX_DEPTH - 2)
        ),
    );
    assert!(load_str(&inside, Path::new("small.urdf"), &LoadOptions::tool("tip")).is_ok());
}

#[test]
fn a_file_beyond_the_size_bound_is_refused_before_parsing() {
    let padding = " ".repeat(MAX_BYTES as usize);
    let text = SMALL.replace(
        "<link name=\"tip\"/>",
        &format!("<link name=\"tip\"/>{padding}"),
    );
    let message = load(&text);
    assert_eq!(
        message,
        format!(
            "small.urdf: {} bytes; a URDF may have at most {MAX_BYTES} bytes",
            text.len()
        )
    );
    let path = std::env::temp_dir().join(format!("telesync-big-{}.urdf", std::process::id()));
    std::fs::write(&path, &text).unwrap();
    let message = refused(load_file(&path, &LoadOptions::tool("tip")));
    std::fs::remove_file(&path).ok();
    assert_eq!(
        message,
        format!(
            "{}: {} bytes; a URDF may have at most {MAX_BYTES} bytes",
            path.display(),
            text.len()
        )
    );
}

#[test]
fn a_file_that_is_not_text_names_the_file() {
    let path = std::env::temp_dir().join(format!("telesync-binary-{}.urdf", std::process::id()));
    std::fs::write(&path, [0x3c, 0x72, 0xff, 0xfe, 0x00]).unwrap();
    let message = refused(load_file(&path, &LoadOptions::tool("tip")));
    std::fs::remove_file(&path).ok();
    assert!(
        message.starts_with(&format!(
            "{}: cannot read the file: invalid utf-8",
            path.display()
        )),
        "{message}"
    );
}

#[test]
fn non_finite_numbers_are_refused_at_their_element() {
    let cases = [
        (
            r#"<origin xyz="0 0 0.2" rpy="0 0 0"/>"#,
            r#"<origin xyz="0 nan 0.2" rpy="0 0 0"/>"#,
            11,
            r#"<origin xyz="0 nan 0.2">: expected 3 finite numbers separated by spaces (m)"#,
        ),
        (
            r#"<origin xyz="0 0 0.2" rpy="0 0 0"/>"#,
            r#"<origin xyz="0 0 0.2" rpy="0 inf 0"/>"#,
            11,
            r#"<origin rpy="0 inf 0">: expected 3 finite numbers separated by spaces (roll, pitch, yaw in rad)"#,
        ),
        (
            r#"<origin xyz="0 0 0.1" rpy="0 0 0"/>"#,
            r#"<origin xyz="0 0 NaN" rpy="0 0 0"/>"#,
            5,
            r#"<origin xyz="0 0 NaN">: expected 3 finite numbers separated by spaces (m)"#,
        ),
        (
            r#"<axis xyz="0 1 0"/>"#,
            r#"<axis xyz="0 -inf 0"/>"#,
            12,
            r#"<axis xyz="0 -inf 0">: expected 3 finite numbers separated by spaces, not all zero"#,
        ),
        (
            r#"lower="-1""#,
            r#"lower="-inf""#,
            13,
            r#"<limit lower="-inf">: expected a finite number (rad or m)"#,
        ),
        (
            r#"effort="5""#,
            r#"effort="1e400""#,
            13,
            r#"<limit effort="1e400">: expected a finite number ≥ 0 (0 for none)"#,
        ),
        (
            r#"<mass value="1.0"/>"#,
            r#"<mass value="nan"/>"#,
            5,
            r#"<mass value="nan">: expected a finite number ≥ 0 (kg)"#,
        ),
        (
            r#"ixx="0.01""#,
            r#"ixx="inf""#,
            5,
            r#"<inertia ixx="inf">: expected a finite number (kg·m²)"#,
        ),
    ];
    for (from, to, line, says) in cases {
        let text = SMALL.replacen(from, to, 1);
        assert_ne!(text, SMALL);
        let message = load(&text);
        assert_eq!(message, format!("small.urdf:{line}: {says}"));
        assert_says_it_once(&message);
    }
}

#[test]
fn what_the_old_parser_said_without_a_line_now_has_one() {
    let cases = [
        (r#"<mass value="1.0"/>"#, r#"<mass value="heavy"/>"#, r#"small.urdf:5: <mass value="heavy">: expected a finite number ≥ 0 (kg)"#),
        (r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="y"/>"#, r#"small.urdf:12: <axis xyz="y">: expected 3 finite numbers separated by spaces, not all zero"#),
        (r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 1"/>"#, r#"small.urdf:12: <axis xyz="0 1">: expected 3 finite numbers separated by spaces, not all zero"#),
        (r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 1 0 0"/>"#, r#"small.urdf:12: <axis xyz="0 1 0 0">: expected 3 finite numbers separated by spaces, not all zero"#),
        ("    <parent link=\"base\"/>\n", "", "small.urdf:8: <joint>: joint `shoulder`: expected a <parent link=\"…\"/>"),
        (r#"<child link="arm"/>"#, r#"<child/>"#, "small.urdf:10: <child> has no `link` attribute; expected the name of a link"),
        (r#"<joint name="shoulder" type="revolute">"#, r#"<joint type="revolute">"#, "small.urdf:8: <joint> has no `name` attribute; expected a name"),
        (r#"<link name="arm">"#, r#"<link>"#, "small.urdf:4: <link> has no `name` attribute; expected a name"),
        (r#"type="revolute""#, r#"type="hinge""#, r#"small.urdf:8: <joint type="hinge">: expected revolute, continuous, prismatic, fixed, floating or planar"#),
        (r#"<mass value="1.0"/>"#, "", "small.urdf:5: <inertial>: link `arm`: expected a <mass value=\"…\"/> (kg)"),
        (r#"<axis xyz="0 1 0"/>"#, r#"<axis xyz="0 0 0"/>"#, "small.urdf:12: joint `shoulder` has axis [0.0, 0.0, 0.0]; an axis must be a non-zero finite vector"),
        (r#"<child link="arm"/>"#, r#"<child link="elbow"/>"#, "small.urdf:8: joint `shoulder` names child link `elbow`, which does not exist"),
        (r#"lower="-1" upper="1""#, r#"lower="1" upper="-1""#, "small.urdf:13: joint `shoulder`: the lower limit is 1, expected a number not above the upper limit"),
    ];
    for (from, to, says) in cases {
        let text = SMALL.replacen(from, to, 1);
        assert_ne!(text, SMALL, "{from}");
        let message = load(&text);
        assert_eq!(message, says);
        assert_says_it_once(&message);
    }
}

#[test]
fn duplicate_names_are_refused_with_both_lines() {
    let text = SMALL.replace(
        "  <link name=\"tip\"/>",
        "  <link name=\"tip\"/>\n  <link name=\"arm\"/>",
    );
    assert_eq!(
        load(&text),
        "small.urdf:8: a second link named `arm`; the first is at line 4"
    );
    let text = SMALL.replace(
        "</robot>",
        "  <joint name=\"shoulder\" type=\"fixed\"><parent link=\"tip\"/><child link=\"base\"/></joint>\n</robot>",
    );
    assert_eq!(
        load(&text),
        "small.urdf:16: a second joint named `shoulder`; the first is at line 8"
    );
}

#[test]
fn a_loop_of_joints_is_refused() {
    let text = SMALL.replace(
        "</robot>",
        "  <joint name=\"back\" type=\"fixed\"><parent link=\"tip\"/><child link=\"base\"/></joint>\n</robot>",
    );
    let message = refused(Urdf::parse(&text, Path::new("small.urdf")));
    assert!(
        message.starts_with("small.urdf:") && message.contains("closes a loop"),
        "{message}"
    );
}

#[test]
fn a_malformed_file_names_its_line_and_column_once() {
    let text = SMALL.replace("<link name=\"tip\"/>", "<link name=\"tip\">");
    let message = load(&text);
    assert_eq!(
        message,
        "small.urdf:16:1: malformed XML: expected 'link' tag, not 'robot'"
    );
    assert_says_it_once(&message);
    let text = SMALL.replace("robot", "robt");
    assert_eq!(
        load(&text),
        "small.urdf:2: <robt>: expected the root element <robot>"
    );
}

/// A chain of `joints` revolute joints, each carrying a 1 kg link.
fn long_chain(joints: usize) -> String {
    let mut text = String::from("<robot name=\"snake\">\n<link name=\"l0\"/>\n");
    for i in 1..=joints {
        text.push_str(&format!(
            "<link name=\"l{i}\"><inertial><origin xyz=\"0.05 0 0\"/><mass value=\"1\"/><inertia ixx=\"0.001\" ixy=\"0\" ixz=\"0\" iyy=\"0.001\" iyz=\"0\" izz=\"0.001\"/></inertial></link>\n\
             <joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{}\"/><child link=\"l{i}\"/><origin xyz=\"0.1 0 0\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n",
            i - 1
        ));
    }
    text + "</robot>"
}

#[test]
fn a_chain_longer_than_the_algorithms_take_is_refused_with_the_bound() {
    let max = telesync_core::RobotModel::MAX_DOF;
    let options = LoadOptions::tool(format!("l{max}"));
    let model = load_str(&long_chain(max), Path::new("snake.urdf"), &options).unwrap();
    assert_eq!(model.dof(), max);
    let tool = format!("l{}", max + 1);
    let message = refused(load_str(
        &long_chain(max + 1),
        Path::new("snake.urdf"),
        &LoadOptions::tool(tool.as_str()),
    ));
    assert_eq!(
        message,
        format!(
            "snake.urdf:{}: the chain from `l0` to `{tool}` has {} moving joints; telesync takes at most {max}",
            2 * (max + 1) + 1,
            max + 1
        )
    );
}
