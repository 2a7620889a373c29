//! Scenarios: the embedded paper experiment builds, and bad scenarios get errors naming the line.

use std::path::Path;

use telesync_sim::scenario::{Scenario, PAPER_SCENARIO};

fn build_error(text: &str) -> String {
    match Scenario::parse(text, Path::new("bad.toml")) {
        Err(e) => e.to_string(),
        Ok(s) => s
            .build()
            .expect_err("the scenario must be rejected")
            .to_string(),
    }
}

fn line_of(needle: &str) -> usize {
    PAPER_SCENARIO
        .lines()
        .position(|l| l.contains(needle))
        .expect("the key is in the scenario")
        + 1
}

#[test]
fn the_embedded_paper_scenario_builds() {
    let setup = Scenario::paper().build().unwrap();
    assert_eq!(setup.slave.dof(), 3);
    assert_eq!(setup.params.kp, vec![1000.0, 1000.0]);
    assert_eq!(setup.obstacles.len(), 1);
    assert!((setup.duration - 60.0).abs() < 1e-12 && setup.compare_pid_only);
    assert!((setup.slave.joints[0].armature - 0.0017).abs() < 1e-5);
}

#[test]
fn an_unknown_key_is_named_with_its_line() {
    let text = PAPER_SCENARIO.replace("substeps = 2", "substeps = 2\nsubstep_count = 2");
    let message = build_error(&text);
    let line = line_of("substeps = 2") + 1;
    assert!(
        message.starts_with(&format!("bad.toml:{line}:")),
        "{message}"
    );
    assert!(
        message.contains("unknown field `substep_count`"),
        "{message}"
    );
}

#[test]
fn a_value_of_the_wrong_type_is_named_with_its_line() {
    let text = PAPER_SCENARIO.replace("period_s = 0.002", "period_s = \"fast\"");
    let message = build_error(&text);
    assert!(
        message.starts_with(&format!("bad.toml:{}:", line_of("period_s = 0.002"))),
        "{message}"
    );
}

#[test]
fn a_value_out_of_range_is_named_with_its_line() {
    let text = PAPER_SCENARIO.replace("period_s = 0.002", "period_s = -0.002");
    let message = build_error(&text);
    assert!(
        message.starts_with(&format!("bad.toml:{}:", line_of("period_s = 0.002"))),
        "{message}"
    );
    assert!(message.contains("period_s"), "{message}");
    let text = PAPER_SCENARIO.replace("gamma = [0.1]", "gamma = [0.1, 0.1]");
    let message = build_error(&text);
    assert!(
        message.starts_with(&format!("bad.toml:{}:", line_of("gamma = [0.1]"))),
        "{message}"
    );
    assert!(message.contains("one per joint (3)"), "{message}");
}

#[test]
fn a_missing_or_malformed_urdf_is_reported() {
    let text = PAPER_SCENARIO.replace("builtin:slave_planar3", "no_such_robot.urdf");
    let message = build_error(&text);
    assert!(
        message.contains("no_such_robot.urdf") && message.contains("cannot read"),
        "{message}"
    );
    let dir = std::env::temp_dir().join(format!("telesync-scenario-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("broken.urdf"),
        "<robot name=\"x\">\n  <link name=\"a\">\n</robot>\n",
    )
    .unwrap();
    let path = dir.join("s.toml");
    std::fs::write(
        &path,
        PAPER_SCENARIO.replace("builtin:slave_planar3", "broken.urdf"),
    )
    .unwrap();
    let message = Scenario::load(&path)
        .unwrap()
        .build()
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("broken.urdf:3:") && message.contains("malformed XML"),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn an_unreachable_target_is_refused() {
    let text = PAPER_SCENARIO.replace("origin_m = [0.10, -0.3025]", "origin_m = [0.40, -0.3025]");
    let message = build_error(&text);
    assert!(message.contains("origin_m"), "{message}");
    assert!(
        message.contains("unreachable target") || message.contains("leaves the master's workspace"),
        "{message}"
    );
}

#[test]
fn an_obstacle_path_through_the_base_is_refused() {
    let text = PAPER_SCENARIO.replace("[26.0, 0.03, -0.28]", "[26.0, 0.0, -0.01]");
    let message = build_error(&text);
    assert!(
        message.contains("passes over the slave's base"),
        "{message}"
    );
}

#[test]
fn a_character_the_font_lacks_is_named() {
    let text = PAPER_SCENARIO.replace("text = \"meca\"", "text = \"mécanique\"");
    let message = build_error(&text);
    assert!(message.contains("'é' (position 2)"), "{message}");
}
