//! The `telesync` command end to end: the paper's experiment and its outcomes, the model,
//! detection and calibration commands, interrupted runs, and the benchmark's report.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

fn telesync() -> Command {
    Command::new(env!("CARGO_BIN_EXE_telesync"))
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("telesync-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// How long the threads of process `pid` have waited for a CPU, the longest of them: the time
/// Linux kept them runnable but not running (/proc/PID/task/*/schedstat, second field, ns).
/// Zero where Linux does not say, or once the process has gone.
fn cpu_wait(pid: u32) -> Duration {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return Duration::ZERO;
    };
    let waited = tasks.filter_map(|t| {
        let text = std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok()?;
        text.split_whitespace().nth(1)?.parse::<u64>().ok()
    });
    Duration::from_nanos(waited.max().unwrap_or(0))
}

/// Longest a wait may take in wall time, however loaded the machine.
const HARD_BOUND: Duration = Duration::from_secs(600);

/// Waits until `done(child)`, for `what`. Fails past `limit` of the child's own time (wall time
/// less its wait for a CPU, [`cpu_wait`]): our code hung or is too slow. Returns `false`, and
/// says why, when the machine held it back past [`HARD_BOUND`] of wall time.
fn wait_until(
    child: &mut Child,
    limit: Duration,
    what: &str,
    mut done: impl FnMut(&mut Child) -> bool,
) -> bool {
    let start = Instant::now();
    let mut waited = Duration::ZERO;
    while !done(child) {
        waited = waited.max(cpu_wait(child.id()));
        let wall = start.elapsed();
        assert!(
            wall.saturating_sub(waited) < limit,
            "the run did not {what} within {limit:?} of its own time ({wall:.1?} of wall time, \
             {waited:.1?} of it waiting for a CPU)"
        );
        if wall > HARD_BOUND {
            println!(
                "the machine kept the run waiting for a CPU {waited:.1?} of its {wall:.1?}: it \
                 did not {what} in time, and this test does not apply to this run"
            );
            return false;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    true
}

/// Waits until `child` has written `bytes` of `log` (see [`wait_until`]; it must not exit
/// first).
fn wait_for_log(child: &mut Child, log: &Path, bytes: u64) -> bool {
    let what = format!("write {bytes} bytes of its log");
    wait_until(child, Duration::from_secs(60), &what, |c| {
        if let Some(status) = c.try_wait().unwrap() {
            panic!("the run ended ({status}) before it could {what}");
        }
        std::fs::metadata(log).map(|m| m.len()).unwrap_or(0) >= bytes
    })
}

fn models() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models")
}

#[test]
fn the_default_experiment_reproduces_the_papers_outcomes() {
    let out = temp_dir("run");
    let status = telesync()
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["scenario"], "paper-writing-meca");
    let optimal = &summary["runs"]["optimal"];
    let pid = &summary["runs"]["pid_only"];
    for run in [optimal, pid] {
        assert_eq!(
            run["camera"], "vision",
            "the default experiment sees the obstacle through the camera"
        );
        let error = run["max_error_m_after_transient"].as_f64().unwrap();
        assert!(
            error < 0.01,
            "synchronization error {error} m after the first 3 s"
        );
        assert_eq!(run["joint_limits_respected"], true);
        assert_eq!(run["rejected_steps"], 0);
        assert_eq!(run["completed"], true);
        assert_eq!(run["interrupted"], false);
        assert_eq!(run["ticks"], run["ticks_planned"]);
    }
    assert_eq!(summary["completed"], true);
    assert_eq!(summary["interrupted"], false);
    assert!(summary["paper_outcomes"]
        .as_object()
        .unwrap()
        .values()
        .all(|v| v == true));
    assert!(!out.join("summary.json.tmp").exists());
    // τ_O = 0: link 2 hits the obstacle. Optimal term on: nothing does.
    assert_eq!(pid["collided"], true);
    assert!(pid["collision_links"]
        .as_array()
        .unwrap()
        .contains(&Value::from(2)));
    assert_eq!(optimal["collided"], false);
    assert!(optimal["first_collision_s"].is_null());
    assert!(optimal["min_clearance_m"]
        .as_array()
        .unwrap()
        .iter()
        .all(|c| c.as_f64().unwrap() > 0.0));
    // Bounded sensitivities and a small optimal term, as the independent implementations found.
    assert!(optimal["max_abs_sensitivity"].as_f64().unwrap() < 100.0);
    assert!(optimal["max_abs_tau_o_nm"].as_f64().unwrap() < 1.0);
    for key in [
        "transient_s",
        "rms_error_m_after_transient",
        "max_abs_q_rad",
        "joint_limit_rad",
        "max_abs_tau_nm",
        "wall_s",
    ] {
        assert!(!optimal[key].is_null(), "summary key {key}");
    }
    for key in ["p50", "p99", "max"] {
        assert!(optimal["controller_step_ns"][key].as_f64().unwrap() > 0.0);
    }
    // Logs: a header and one full row per 2 ms tick.
    let log = std::fs::read_to_string(out.join("log.csv")).unwrap();
    let mut lines = log.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "t");
    assert!(
        header.contains(&"tau_o3")
            && header.contains(&"obstacle1_measured_x")
            && header.contains(&"clearance2")
    );
    assert_eq!(lines.clone().count(), 30_000);
    assert!(lines.all(|l| l.split(',').count() == header.len()));
    assert!(out.join("log_pid_only.csv").exists());
    for figure in [
        "fig4_trajectories",
        "fig5_errors",
        "fig6_configurations",
        "fig7_joints",
    ] {
        for ext in ["png", "svg"] {
            let path = out.join(format!("{figure}.{ext}"));
            assert!(
                std::fs::metadata(&path)
                    .map(|m| m.len() > 10_000)
                    .unwrap_or(false),
                "{}",
                path.display()
            );
        }
    }
    let animation = std::fs::read_to_string(out.join("animation.svg")).unwrap();
    assert_eq!(
        animation.matches("<animate ").count(),
        4,
        "two arms and the obstacle's x and y"
    );
    std::fs::remove_dir_all(&out).ok();
}

#[test]
fn the_model_command_prints_the_slave_at_rest() {
    let output = telesync()
        .arg("model")
        .arg(models().join("slave_planar3.urdf"))
        .args(["--tool", "tool", "--q", "0,0,0", "--gravity", "0,-9.81,0"])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let json: Value = serde_json::from_slice(&output.stdout).unwrap();
    let tool: Vec<f64> = json["tool_position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!((tool[0]).abs() < 1e-12 && (tool[1] + 0.452).abs() < 1e-12);
    assert_eq!(json["link_end_positions"].as_array().unwrap().len(), 3);
    assert_eq!(json["jacobian"].as_array().unwrap().len(), 3);
    let m33 = json["mass_matrix"][2][2].as_f64().unwrap();
    assert!(
        (m33 - (0.2 * 0.102 * 0.102 / 3.0 + 3.8e-7 * 66.9 * 66.9)).abs() < 1e-12,
        "M33 = {m33}"
    );
    // Hanging straight down: no gravity torque, no motion, potential energy −Σ m g y < 0... at the base.
    for key in ["gravity_torque", "bias", "acceleration"] {
        assert!(
            json[key]
                .as_array()
                .unwrap()
                .iter()
                .all(|x| x.as_f64().unwrap().abs() < 1e-12),
            "{key}"
        );
    }
    assert_eq!(json["kinetic_energy"].as_f64().unwrap(), 0.0);
    assert!(json["potential_energy"].as_f64().unwrap() < 0.0);
}

#[test]
fn bad_model_input_names_what_is_wrong() {
    let output = telesync()
        .arg("model")
        .arg(models().join("slave_planar3.urdf"))
        .args(["--tool", "tool", "--q", "0,nan,0"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("q[1] is not finite"));
    let output = telesync()
        .arg("model")
        .arg(models().join("arm7.urdf"))
        .args(["--tool", "hand", "--q", "0"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&output.stderr).contains("no link named `hand`"));
}

#[test]
fn detection_finds_a_rendered_obstacle_through_a_written_calibration() {
    let dir = temp_dir("detect");
    let calibration = dir.join("calib.toml");
    let status = telesync()
        .args(["calibrate", "--view", "640,480,0,-0.225,640", "--out"])
        .arg(&calibration)
        .status()
        .unwrap();
    assert!(status.success());
    // A frame of the simulated camera with one disk at (-0.1, -0.3) m.
    let view = telesync_vision::Calibration::load(&calibration).unwrap();
    let obstacles = [(nalgebra::Vector3::new(-0.1, -0.3, 0.0), 0.02)];
    let scene = telesync_sim::sensors::SceneView {
        time: 0.0,
        obstacles: &obstacles,
        links: &[],
        link_radius: 0.01,
    };
    let config = telesync_vision::RenderConfig {
        width: 640,
        height: 480,
        view,
        link_level: 40,
        pixel_noise: 0.0,
        blur: 0.0,
    };
    let mut frame = image::GrayImage::new(1, 1);
    telesync_vision::render_scene(
        &scene,
        &config,
        &mut telesync_sim::stats::Gaussian::new(1),
        &mut frame,
    )
    .unwrap();
    frame.save(dir.join("frame_000.png")).unwrap();
    let output = telesync()
        .arg("detect")
        .arg(&dir)
        .arg("--calibration")
        .arg(&calibration)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let json: Value = serde_json::from_slice(&output.stdout).unwrap();
    let found = &json["detections"][0]["workspace_m"];
    assert!(
        (found[0].as_f64().unwrap() + 0.1).abs() < 5e-4
            && (found[1].as_f64().unwrap() + 0.3).abs() < 5e-4,
        "{json}"
    );
    // An unreadable frame is a clear error naming it.
    std::fs::write(dir.join("frame_001.png"), b"broken").unwrap();
    let output = telesync()
        .arg("detect")
        .arg(dir.join("frame_001.png"))
        .arg("--calibration")
        .arg(&calibration)
        .output()
        .unwrap();
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("frame_001.png"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_run_stopped_midway_leaves_complete_rows() {
    let dir = temp_dir("stopped");
    let long = telesync_sim::scenario::PAPER_SCENARIO
        .replace("duration_s = 60.0", "duration_s = 3600.0")
        .replace("write_end_s = 57.0", "write_end_s = 3500.0")
        .replace("mode = \"vision\"", "mode = \"true_position\"");
    std::fs::write(dir.join("long.toml"), long).unwrap();
    let mut child = telesync()
        .arg("run")
        .arg(dir.join("long.toml"))
        .args(["--quiet", "--no-figures", "--out"])
        .arg(dir.join("out"))
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let log = dir.join("out/log.csv");
    if !wait_for_log(&mut child, &log, 2_000_000) {
        child.kill().unwrap();
        return;
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let mut text = std::fs::read_to_string(&log).unwrap();
    // The log writes whole rows, 64 KiB at a time; but a SIGKILL that lands inside that write
    // makes Linux return it short at a page boundary of the file (the kernel checks for a fatal
    // signal between pages), which no user-space writer can prevent. So the log ends on a whole
    // row or at such a boundary, and every row before is whole.
    if !text.ends_with('\n') {
        assert_eq!(
            text.len() % 4096,
            0,
            "the log ends mid-row away from a page boundary"
        );
        let last_row_end = text.rfind('\n').expect("the header is whole") + 1;
        text.truncate(last_row_end);
    }
    let mut lines = text.lines();
    let columns = lines.next().unwrap().split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() > 1000);
    assert!(rows.iter().all(|r| r.split(',').count() == columns));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_benchmark_reports_every_measure() {
    let output = telesync()
        .args(["bench", "--quick", "--json"])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let json: Value = serde_json::from_slice(&output.stdout).unwrap();
    let steps = &json["controller_step_ns"];
    for robot in ["planar3", "planar3_guard_silent", "arm7"] {
        for p in ["p50", "p99"] {
            assert!(steps[robot][p].as_f64().unwrap() > 0.0);
        }
    }
    // Each 3-DOF state is the one its label says: the guard acts on every timed step of the
    // first, on none of the second.
    let count = |robot: &str, key: &str| steps[robot][key].as_u64().unwrap();
    assert!(count("planar3", "timed_steps") > 0);
    assert_eq!(
        count("planar3", "guarded_steps"),
        count("planar3", "timed_steps")
    );
    assert_eq!(count("planar3_guard_silent", "guarded_steps"), 0);
    // The paper run's own steps: all 30 000 of its ticks (60 s at 500 Hz), the guard acting on
    // some of the start's and not on the rest.
    for p in ["p50", "p99"] {
        assert!(steps["planar3_paper_run"][p].as_f64().unwrap() > 0.0);
    }
    assert_eq!(count("planar3_paper_run", "timed_steps"), 30_000);
    let guarded = count("planar3_paper_run", "guarded_steps");
    assert!(guarded > 0 && guarded < 1_000, "{guarded} guarded ticks");
    for key in [
        "planar3_f64",
        "planar3_dual",
        "arm7_f64",
        "arm7_dual",
        "planar3_aba_f64",
        "planar3_aba_dual",
        "arm7_aba_f64",
        "arm7_aba_dual",
    ] {
        assert!(json["forward_dynamics_ns"][key].as_f64().unwrap() > 0.0);
    }
    for key in ["wall_s", "realtime_factor", "wall_s_with_camera"] {
        assert!(json["paper_run"][key].as_f64().unwrap() > 0.0);
    }
    // CPU time where Linux gives it, and never more than the wall time its threads ran in.
    if std::path::Path::new("/proc/thread-self/schedstat").exists() {
        let run = &json["paper_run"];
        let (cpu, wall, threads) = (
            run["cpu_s"].as_f64().unwrap(),
            run["wall_s"].as_f64().unwrap(),
            run["threads"].as_f64().unwrap(),
        );
        assert!(
            cpu > 0.0 && cpu <= wall * threads * 1.01,
            "CPU {cpu} s in {wall} s on {threads} threads"
        );
    }
    // The clock's own cost is part of every step time, and smaller than the cheapest step.
    let clock = json["clock_ns_p50"].as_f64().unwrap();
    assert!(clock >= 0.0 && clock < steps["planar3_guard_silent"]["p50"].as_f64().unwrap());
    assert!(json["vision_frame_ms"].as_f64().unwrap() > 0.0);
    let dofs: Vec<u64> = json["scaling"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["dof"].as_u64().unwrap())
        .collect();
    assert_eq!(dofs, vec![3, 7, 14, 28]);
}

/// The paper's experiment cut to 6 s with the true-position camera and one run, edited.
fn short_scenario(dir: &Path, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = telesync_sim::scenario::PAPER_SCENARIO
        .replacen("duration_s = 60.0", "duration_s = 6.0", 1)
        .replacen("write_end_s = 57.0", "write_end_s = 5.9", 1)
        .replacen("compare_pid_only = true", "compare_pid_only = false", 1)
        .replacen("mode = \"vision\"", "mode = \"true_position\"", 1);
    for (from, to) in edits {
        assert!(text.contains(from), "{from}");
        text = text.replacen(from, to, 1);
    }
    let path = dir.join("short.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn read_summary(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn a_run_with_rejected_steps_claims_nothing_and_leaves_nothing_stale() {
    let dir = temp_dir("rejected");
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    // What an earlier, complete run left.
    let old = r#"{"completed": true, "paper_outcomes": {"optimal_no_collision": true}}"#;
    std::fs::write(out.join("summary.json"), old).unwrap();
    for name in [
        "fig4_trajectories.png",
        "fig7_joints.svg",
        "animation.svg",
        "log_pid_only.csv",
    ] {
        std::fs::write(out.join(name), "old").unwrap();
    }
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let scenario = short_scenario(&dir, &[("kp = [1000.0, 1000.0]", "kp = [1e300, 1e300]")]);
    let output = telesync()
        .arg("run")
        .arg(&scenario)
        .args(["--quiet", "--no-figures", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stdout}");
    assert!(
        stdout.contains("REJECTED") && stdout.contains("paper outcomes not claimed"),
        "{stdout}"
    );
    assert!(stderr.contains("did not complete"), "{stderr}");
    let summary = read_summary(&out);
    assert_eq!(summary["completed"], false);
    assert!(summary["paper_outcomes"].is_null(), "{summary}");
    let run = &summary["runs"]["optimal"];
    assert_eq!(run["completed"], false);
    assert!(run["rejected_steps"].as_u64().unwrap() > 0);
    assert!(run["first_rejected_step_s"].as_f64().is_some());
    assert!(run["first_rejection_reason"].as_str().is_some());
    for name in [
        "fig4_trajectories.png",
        "fig7_joints.svg",
        "animation.svg",
        "log_pid_only.csv",
    ] {
        assert!(!out.join(name).exists(), "{name} is stale");
    }
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn ctrl_c_stops_the_run_with_complete_logs_and_an_interrupted_summary() {
    let dir = temp_dir("interrupted");
    let long = telesync_sim::scenario::PAPER_SCENARIO
        .replace("duration_s = 60.0", "duration_s = 3600.0")
        .replace("write_end_s = 57.0", "write_end_s = 3500.0")
        .replace("mode = \"vision\"", "mode = \"true_position\"");
    std::fs::write(dir.join("long.toml"), long).unwrap();
    let out = dir.join("out");
    let mut child = telesync()
        .arg("run")
        .arg(dir.join("long.toml"))
        .args(["--quiet", "--no-figures", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let log = out.join("log.csv");
    if !wait_for_log(&mut child, &log, 500_000) {
        child.kill().unwrap();
        return;
    }
    let sent = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let mut status = None;
    let stopped = wait_until(
        &mut child,
        Duration::from_secs(120),
        "stop after Ctrl-C",
        |c| {
            status = c.try_wait().unwrap();
            status.is_some()
        },
    );
    let Some(status) = status.filter(|_| stopped) else {
        child.kill().ok();
        return;
    };
    assert!(!status.success(), "an interrupted run fails");
    let summary = read_summary(&out);
    assert_eq!(summary["interrupted"], true);
    assert_eq!(summary["completed"], false);
    assert!(summary["paper_outcomes"].is_null(), "{summary}");
    // Both runs (they run at once) stop, each log on its last whole row, one row a tick run.
    for (key, file) in [("optimal", "log.csv"), ("pid_only", "log_pid_only.csv")] {
        let run = &summary["runs"][key];
        assert_eq!(run["interrupted"], true, "{key}");
        let ticks = run["ticks"].as_u64().unwrap();
        assert!(ticks > 100 && ticks < run["ticks_planned"].as_u64().unwrap());
        let text = std::fs::read_to_string(out.join(file)).unwrap();
        assert!(text.ends_with('\n'), "{file}");
        let mut lines = text.lines();
        let columns = lines.next().unwrap().split(',').count();
        let rows: Vec<&str> = lines.collect();
        assert_eq!(
            rows.len() as u64,
            ticks,
            "{file}: one complete row per tick run"
        );
        assert!(
            rows.iter().all(|r| r.split(',').count() == columns),
            "{file}"
        );
        println!(
            "{key}: interrupted after {ticks} ticks, {} log rows",
            rows.len()
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
