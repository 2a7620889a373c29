//! Scenarios: the embedded paper experiment builds, and bad scenarios get errors naming the line.

use std::path::Path;

use telesync_core::control::ControllerParams;
use telesync_sim::scenario::{Method, Problem, Scenario, ScenarioError, PAPER_SCENARIO};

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

/// The error of a scenario that must be refused, as a value.
fn refusal(text: &str) -> ScenarioError {
    match Scenario::parse(text, Path::new("bad.toml")) {
        Err(e) => e,
        Ok(s) => s.build().expect_err("the scenario must be refused"),
    }
}

/// Replaces `from` (which must be in the paper scenario) by `to`.
fn paper_with(from: &str, to: &str) -> String {
    assert!(PAPER_SCENARIO.contains(from), "{from}");
    PAPER_SCENARIO.replacen(from, to, 1)
}

/// The line of `needle` in the paper scenario after the first line containing `after`.
fn line_after(after: &str, needle: &str) -> usize {
    let start = line_of(after);
    PAPER_SCENARIO
        .lines()
        .enumerate()
        .skip(start)
        .find(|(_, l)| l.contains(needle))
        .expect("the key is in the scenario")
        .0
        + 1
}

fn assert_refused_at(text: &str, line: usize, key: &str, says: &[&str]) -> ScenarioError {
    let e = refusal(text);
    let message = e.to_string();
    assert_eq!(e.file, Path::new("bad.toml"), "{message}");
    assert_eq!(e.line, Some(line), "{message}");
    assert!(
        message.starts_with(&format!("bad.toml:{line}: ")),
        "{message}"
    );
    assert!(message.contains(key), "{message} names {key}");
    for s in says {
        assert!(message.contains(s), "{message} says {s}");
    }
    e
}

#[test]
fn fixed_size_arrays_take_exactly_their_size() {
    let text = paper_with(
        "gravity = [0.0, -9.81, 0.0]",
        "gravity = [0.0, -9.81, 0.0, 1.0]",
    );
    assert_refused_at(
        &text,
        line_of("gravity ="),
        "invalid length 4",
        &["exactly 3 numbers"],
    );
    let text = paper_with("origin_m = [0.10, -0.3025]", "origin_m = [0.10]");
    assert_refused_at(
        &text,
        line_of("origin_m ="),
        "invalid length 1",
        &["exactly 2"],
    );
    // A flat path is not one waypoint.
    let start = PAPER_SCENARIO.find("path = [\n").unwrap();
    let end = start + PAPER_SCENARIO[start..].find("\n]\n").unwrap() + 3;
    let text = format!(
        "{}path = [0.0, -0.30, -0.28, 20.0, -0.30, -0.28]\n{}",
        &PAPER_SCENARIO[..start],
        &PAPER_SCENARIO[end..]
    );
    let e = refusal(&text);
    assert!(e.to_string().contains("expected a sequence"), "{e}");
    assert_eq!(e.line, Some(line_of("path = [")), "{e}");
    let text = paper_with("[26.0, 0.03, -0.28]", "[26.0, 0.03, -0.28, 1.0]");
    let e = refusal(&text);
    assert!(
        e.to_string().contains("each entry exactly 3 numbers"),
        "{e}"
    );
}

#[test]
fn what_a_run_may_ask_for_is_bounded_and_the_bound_is_said() {
    for huge in ["1e9", "1e6", "3601.0"] {
        let text = paper_with("duration_s = 60.0", &format!("duration_s = {huge}"));
        let e = assert_refused_at(&text, line_of("duration_s"), "duration_s", &["3600 s"]);
        assert!(matches!(e.problem, Problem::OutOfRange { .. }), "{e}");
    }
    for period in ["1e-12", "1000.0", "0.0", "nan"] {
        let text = paper_with("period_s = 0.002", &format!("period_s = {period}"));
        assert_refused_at(
            &text,
            line_of("period_s"),
            "controller.period_s",
            &["0.0001 s ≤ period_s ≤ 0.1 s"],
        );
    }
    // 3600 s at 10 kHz: 3.6·10⁷ ticks.
    let text = paper_with("duration_s = 60.0", "duration_s = 3600.0").replacen(
        "period_s = 0.002",
        "period_s = 0.0001",
        1,
    );
    assert_refused_at(
        &text,
        line_of("duration_s"),
        "duration_s",
        &["at most 10000000"],
    );
    // Shorter than one period: no tick at all.
    let text = paper_with("duration_s = 60.0", "duration_s = 0.0009").replacen(
        "transient_s = 3.0",
        "transient_s = 0.0",
        1,
    );
    assert_refused_at(&text, line_of("duration_s"), "duration_s", &["no tick"]);
    for substeps in ["1000000000", "0", "1001"] {
        let text = paper_with("substeps = 2", &format!("substeps = {substeps}"));
        assert_refused_at(
            &text,
            line_of("substeps = 2"),
            "plant.substeps",
            &["1 ≤ substeps ≤ 1000"],
        );
    }
    // 1000 substeps are allowed, but not for 1.8·10⁶ ticks.
    let text = paper_with("substeps = 2", "substeps = 1000").replacen(
        "duration_s = 60.0",
        "duration_s = 3600.0",
        1,
    );
    assert_refused_at(
        &text,
        line_of("substeps = 2"),
        "plant.substeps",
        &["100000000 plant steps"],
    );
}

#[test]
fn infinite_noise_is_refused() {
    for value in ["inf", "nan", "-0.1"] {
        let text = paper_with("noise_rad = 0.0", &format!("noise_rad = {value}"));
        assert_refused_at(
            &text,
            line_of("noise_rad"),
            "encoders.noise_rad",
            &["finite number ≥ 0"],
        );
        let text = paper_with("noise_m = 0.0", &format!("noise_m = {value}"));
        assert_refused_at(
            &text,
            line_of("noise_m"),
            "camera.noise_m",
            &["a finite number in [0, 1] m"],
        );
    }
}

#[test]
fn errors_are_blamed_on_their_own_key() {
    let text = paper_with("tool_link = \"tool\"", "tool_link = \"hand\"");
    assert_refused_at(&text, line_of("tool_link"), "slave.tool_link", &["`hand`"]);
    let text = paper_with("base_link = \"base\"", "base_link = \"floor\"");
    assert_refused_at(&text, line_of("base_link"), "slave.base_link", &["`floor`"]);
    let text = paper_with("gravity = [0.0, -9.81, 0.0]", "gravity = [0.0, nan, 0.0]");
    assert_refused_at(&text, line_of("gravity ="), "slave.gravity", &["NaN"]);
    let text = paper_with(
        "initial_q = [0.0, 1.5707963267948966, 0.0]",
        "initial_q = [0.0, nan, 0.0]",
    );
    assert_refused_at(
        &text,
        line_after("[master]", "initial_q"),
        "master.initial_q",
        &["finite joint angles"],
    );
}

#[test]
fn messages_do_not_repeat_themselves() {
    let cases = [
        paper_with("period_s = 0.002", "period_s = -0.002"),
        paper_with("kp = [1000.0, 1000.0]", "kp = [1000.0, nan]"),
        paper_with("rho = [0.001]", "rho = [0.0]"),
        paper_with("tool_link = \"tool\"", "tool_link = \"hand\""),
        paper_with("text = \"meca\"", "text = \"mécanique\""),
    ];
    for text in cases {
        let message = refusal(&text).to_string();
        let parts: Vec<&str> = message.split(": ").collect();
        for pair in parts.windows(2) {
            assert_ne!(pair[0], pair[1], "{message}");
        }
        assert!(!message.contains("controller parameter"), "{message}");
    }
}

#[test]
fn a_start_that_cannot_work_is_refused_before_the_run() {
    // The slave hangs along −y at q = 0: an obstacle at (0, −0.2) m sits on link 1 or 2.
    let text = paper_with("[0.0, -0.30, -0.28]", "[0.0, 0.0, -0.2]");
    let e = refusal(&text);
    assert!(matches!(e.problem, Problem::Infeasible(_)), "{e}");
    assert!(e.to_string().contains("overlaps link"), "{e}");
    assert_eq!(e.line, Some(line_of("[0.0, -0.30, -0.28]")), "{e}");
    for q in ["2.618", "-2.618", "3.0"] {
        let text = paper_with(
            "initial_q = [0.0, 0.0, 0.0]",
            &format!("initial_q = [{q}, 0.0, 0.0]"),
        );
        assert_refused_at(
            &text,
            line_of("initial_q = [0.0, 0.0"),
            "slave.initial_q",
            &["strictly inside its limits -2.6180 … 2.6180 rad"],
        );
    }
    let text = paper_with("initial_q = [0.0, 0.0, 0.0]", "initial_q = [0.0, 0.0]");
    assert_refused_at(
        &text,
        line_of("initial_q = [0.0, 0.0"),
        "slave.initial_q",
        &["one per joint (3)"],
    );
}

#[test]
fn methods_are_parsed_and_those_not_built_are_refused() {
    let paper = Scenario::paper();
    assert_eq!(paper.method, Method::Paper);
    assert_eq!(paper.build().unwrap().method, Method::Paper);
    let text = paper_with("method = \"paper\"\n", "");
    assert_eq!(
        Scenario::parse(&text, Path::new("a.toml")).unwrap().method,
        Method::Paper
    );
    for method in Method::ALL {
        let name = method.key();
        let text = paper_with("method = \"paper\"", &format!("method = \"{name}\""));
        assert_eq!(
            Scenario::parse(&text, Path::new("a.toml")).unwrap().method,
            method
        );
        if method.available() {
            let setup = Scenario::parse(&text, Path::new("a.toml"))
                .unwrap()
                .build()
                .unwrap();
            assert_eq!(setup.method, method, "the setup keeps the method");
        } else {
            let e = assert_refused_at(
                &text,
                line_of("method ="),
                "method",
                &[&format!("method `{name}` is not available in this build")],
            );
            assert_eq!(e.problem, Problem::Unavailable(method.key()));
            assert!(!e.to_string().contains("method: method"), "{e}");
        }
    }
    let text = paper_with("method = \"paper\"", "method = \"mpc\"");
    assert_refused_at(
        &text,
        line_of("method ="),
        "unknown variant `mpc`",
        &["closest_point"],
    );
    let text = paper_with(
        "obstacle_distance = \"link_end\"",
        "obstacle_distance = \"closest\"",
    );
    assert_refused_at(
        &text,
        line_of("obstacle_distance ="),
        "unknown variant `closest`",
        &["link_end"],
    );
}

#[test]
fn a_scenario_writes_back_as_toml_that_builds_the_same_run() {
    let paper = Scenario::paper();
    let text = paper.to_toml().unwrap();
    let again = Scenario::parse(&text, Path::new("written.toml")).unwrap();
    assert_eq!(again.to_toml().unwrap(), text);
    let (a, b) = (paper.build().unwrap(), again.build().unwrap());
    assert_eq!(a.params, b.params);
    assert_eq!(a.obstacles, b.obstacles);
    assert_eq!(a.slave_q0, b.slave_q0);
    assert_eq!(a.ticks(), 30_000);
}

#[test]
fn the_paper_scenario_is_the_papers_controller() {
    // One source each: the scenario file for the experiment, ControllerParams::paper in code.
    let setup = Scenario::paper().build().unwrap();
    assert_eq!(setup.params, ControllerParams::paper(3));
}

#[test]
fn urdf_arms_use_their_own_limits_unless_the_scenario_overrides_them() {
    let arm7 = PAPER_SCENARIO
        .replacen(
            "urdf = \"builtin:slave_planar3\"",
            "urdf = \"builtin:arm7\"",
            1,
        )
        .replacen("base_link = \"base\"", "base_link = \"panda_link0\"", 1)
        .replacen("tool_link = \"tool\"", "tool_link = \"panda_link8\"", 1)
        .replacen(
            "gravity = [0.0, -9.81, 0.0]",
            "gravity = [0.0, 0.0, -9.81]",
            1,
        )
        .replacen(
            "initial_q = [0.0, 0.0, 0.0]",
            "initial_q = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]",
            1,
        );
    let setup = Scenario::parse(&arm7, Path::new("arm7.toml"))
        .unwrap()
        .build()
        .unwrap();
    let model = &setup.slave;
    for (i, j) in model.joints.iter().enumerate() {
        let (lo, hi) = (j.limits.lower, j.limits.upper);
        assert!((setup.params.joint_center[i] - 0.5 * (lo + hi)).abs() < 1e-12);
        assert!((setup.params.joint_limit[i] - 0.5 * (hi - lo)).abs() < 1e-12);
    }
    // Joint 4 of the Panda: −3.0718 … −0.0698 rad, not symmetric.
    assert!((setup.params.joint_center[3] - 0.5 * (-3.0718 - 0.0698)).abs() < 1e-12);
    // Starting outside joint 4's range is refused, although inside ±2.618.
    let outside = arm7.replacen("-2.356, 0.0, 1.571", "-0.01, 0.0, 1.571", 1);
    let e = refusal(&outside);
    assert!(
        e.to_string()
            .contains("joint 4 strictly inside its limits -3.0718 … -0.0698 rad"),
        "{e}"
    );
    let overridden = arm7.replacen(
        "barrier_margin_rad",
        "joint_limit_rad = [2.8]\nbarrier_margin_rad",
        1,
    );
    let setup = Scenario::parse(&overridden, Path::new("arm7.toml"))
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(setup.params.joint_limit, vec![2.8; 7]);
    assert_eq!(setup.params.joint_center, vec![0.0; 7]);
}

#[test]
fn the_safety_section_bounds_the_optimal_term_and_names_its_keys() {
    let paper = Scenario::paper().build().unwrap();
    assert!(
        paper.safety.is_none(),
        "no [safety] section: the model's defaults"
    );
    let defaults = paper.safety_params();
    assert!(
        defaults.tau_o_limit.iter().all(|&l| l == 2.5),
        "a quarter of 10 N·m"
    );
    assert!(defaults.limit_guard.enabled && defaults.monitor.enabled);
    let mut text = PAPER_SCENARIO.to_string();
    text.push_str("\n[safety]\ntau_o_limit_nm = 0.05\nlimit_guard_margin_rad = 0.1\n");
    let setup = Scenario::parse(&text, Path::new("s.toml"))
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(setup.safety_params().tau_o_limit, vec![0.05; 3]);
    assert_eq!(setup.safety_params().limit_guard.margin, 0.1);
    // The box holds in a run: the paper's optimal term reaches 0.22 N·m near the obstacle.
    let mut setup = setup;
    setup.duration = 27.0;
    setup.camera.mode = "true_position".into();
    let experiment = telesync_sim::Experiment::new(setup);
    let mut camera = experiment.setup.obstacle_camera().unwrap();
    let summary = experiment
        .run(true, camera.as_mut(), &mut |_| Ok(()), &mut |_| {})
        .unwrap();
    assert!(
        summary.max_abs_tau_o_nm <= 0.05 + 1e-12 && summary.max_abs_tau_o_nm > 0.04,
        "max |τ_O| = {} N·m against a 0.05 N·m box",
        summary.max_abs_tau_o_nm
    );
    let mut bad = PAPER_SCENARIO.to_string();
    bad.push_str("\n[safety]\ntau_o_limit_nm = -1.0\n");
    let e = Scenario::parse(&bad, Path::new("bad.toml"))
        .unwrap()
        .build()
        .unwrap_err();
    let line = bad.lines().count();
    assert_eq!(e.line, Some(line), "{e}");
    assert!(e.to_string().contains("safety.tau_o_limit_nm"), "{e}");
}

#[test]
fn the_arm7_example_builds_with_its_own_limits_and_its_null_space_damped() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/arm7_writing.toml");
    let setup = Scenario::load(&path).unwrap().build().unwrap();
    assert_eq!(setup.slave.dof(), 7);
    assert_eq!(setup.params.null_space_damping, 2.0);
    assert!(setup.params.gravity_compensation);
    // The URDF's asymmetric limits, not the paper's ±2.618 rad.
    assert!(setup.params.joint_center.iter().any(|c| c.abs() > 0.1));
    assert!(setup
        .params
        .joint_limit
        .iter()
        .all(|l| (*l - 2.618).abs() > 1e-3));
}
