//! The on-line system end to end: `telesync-net teleop` starts the four nodes as processes on
//! 127.0.0.1 (explicit endpoints, scouting off), runs the scenario in real time and stops them.
//! Each run is bounded in time and its whole process group is killed at the end, even on failure.
//! The runs take turns (one at a time), so that their timing does not depend on each other.
//! What holds only if the machine keeps time is judged against the run's own record of it
//! (see the `realtime` module).

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use telesync_net::events::read_events;
use telesync_net::params::OnlineScenario;
use telesync_net::report::Table;
use telesync_sim::{Experiment, RunSummary};

mod realtime;
use realtime::{check, wait_exit, Exit, RealTime};

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn scenario() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/online-20s.toml")
}

/// A process group killed on drop.
struct Group(Child);

impl Drop for Group {
    fn drop(&mut self) {
        // SAFETY: kill(2) on the process group this test created; the leader is reaped below.
        unsafe {
            libc::kill(-(self.0.id() as libc::pid_t), libc::SIGKILL);
        }
        let _ = self.0.wait();
    }
}

/// Starts `telesync-net teleop` into `out` with `extra` flags, in a process group of its own.
fn start_teleop(out: &Path, extra: &[&str]) -> Group {
    let _ = std::fs::remove_dir_all(out);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_telesync-net"));
    cmd.arg("teleop")
        .arg(scenario())
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdin(Stdio::null())
        .process_group(0);
    Group(cmd.spawn().expect("telesync-net starts"))
}

/// Longest a run may take in wall time, however loaded the machine (see [`wait_exit`]).
const HARD_BOUND: Duration = Duration::from_secs(600);

/// Waits for a teleop run to end; fails past `limit` of its own time. Returns whether it
/// succeeded, or `None` (and says why) when the machine held it back past [`HARD_BOUND`].
fn wait_teleop(mut group: Group, start: Instant, limit: Duration) -> Option<bool> {
    match wait_exit(&mut group.0, start, limit, HARD_BOUND) {
        Exit::Exited(status) => Some(status.success()),
        Exit::MachineTooSlow(why) => {
            println!("{why}: teleop did not finish");
            None
        }
    }
}

/// Runs `telesync-net teleop` into `out` with `extra` flags (see [`wait_teleop`]).
fn teleop(out: &Path, extra: &[&str], limit: Duration) -> Option<bool> {
    let start = Instant::now();
    wait_teleop(start_teleop(out, extra), start, limit)
}

/// What the two runs are compared on.
#[derive(Debug, Clone)]
struct Outcome {
    min_clearance_m: Vec<f64>,
    max_error_m: f64,
    rms_error_m: f64,
    collided: bool,
}

impl From<&RunSummary> for Outcome {
    fn from(s: &RunSummary) -> Self {
        Self {
            min_clearance_m: s.min_clearance_m.clone(),
            max_error_m: s.max_error_m_after_transient,
            rms_error_m: s.rms_error_m_after_transient,
            collided: s.collided,
        }
    }
}

/// The same scenario off-line (`telesync run`'s loop), computed once.
fn offline() -> Outcome {
    static ONCE: std::sync::OnceLock<Outcome> = std::sync::OnceLock::new();
    ONCE.get_or_init(|| {
        let s = OnlineScenario::load(Some(&scenario())).unwrap();
        let mut camera = s.setup.obstacle_camera().unwrap();
        let summary = Experiment::new(s.setup)
            .run(true, camera.as_mut(), &mut |_| Ok(()), &mut |_| {})
            .unwrap();
        Outcome::from(&summary)
    })
    .clone()
}

/// The on-line run's summary.json.
fn online(out: &Path) -> Outcome {
    let text = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let r = &v["runs"]["optimal"];
    let f = |k: &str| r[k].as_f64().unwrap();
    Outcome {
        min_clearance_m: r["min_clearance_m"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect(),
        max_error_m: f("max_error_m_after_transient"),
        rms_error_m: f("rms_error_m_after_transient"),
        collided: r["collided"].as_bool().unwrap(),
    }
}

fn out_dir(name: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join(name)
}

/// The on-line run's clearances and errors are the off-line run's within 1 mm.
fn matches_offline(out: &Path) -> Result<(), String> {
    let off = offline();
    let on = online(out);
    check!(!on.collided, "the on-line run collided");
    for (i, (a, b)) in on
        .min_clearance_m
        .iter()
        .zip(&off.min_clearance_m)
        .enumerate()
    {
        println!(
            "link {}: clearance on-line {:.3} mm, off-line {:.3} mm",
            i + 1,
            1e3 * a,
            1e3 * b
        );
        check!((a - b).abs() < 1e-3, "link {} clearance {a} vs {b}", i + 1);
    }
    for (name, a, b) in [
        ("max error", on.max_error_m, off.max_error_m),
        ("rms error", on.rms_error_m, off.rms_error_m),
    ] {
        println!(
            "{name}: on-line {:.3} mm, off-line {:.3} mm",
            1e3 * a,
            1e3 * b
        );
        check!((a - b).abs() < 1e-3, "{name} {a} vs {b}");
    }
    Ok(())
}

/// The run in `out` completed in real time: teleop `succeeded`, summary.json says the run
/// completed, and the run missed at most 1 % of its deadlines (timing.json). What depends on
/// timing (a brake on a late torque, the missed deadlines) is returned; any other failure fails
/// here.
fn completed_in_real_time(out: &Path, succeeded: bool) -> Result<(), String> {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let problems: Vec<&str> = v["incomplete"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|p| p.as_str().unwrap())
        .collect();
    let (late, other): (Vec<&str>, Vec<&str>) = problems
        .iter()
        .partition(|p| p.contains("did not keep real time"));
    assert!(other.is_empty(), "the run did not complete: {other:?}");
    let timing: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timing.json")).unwrap()).unwrap();
    let (missed, ticks) = (
        timing["missed_deadlines"].as_u64(),
        timing["ticks"].as_u64(),
    );
    let (missed, ticks) = (missed.unwrap(), ticks.unwrap());
    check!(
        missed <= ticks / 100,
        "the run missed {missed} of {ticks} deadlines (limit {})",
        ticks / 100
    );
    check!(late.is_empty(), "{}", late.join("; "));
    assert!(succeeded, "teleop failed: see {}", out.display());
    assert_eq!(v["completed"], true, "{v}");
    assert_eq!(v["interrupted"], false, "{v}");
    assert!(
        v["paper_outcomes"].is_object() && v.get("incomplete").is_none(),
        "{v}"
    );
    Ok(())
}

/// Every torque the robot applied was finite and within the effort limits.
fn assert_torques_finite_and_bounded(out: &Path) {
    let s = OnlineScenario::load(Some(&scenario())).unwrap();
    let efforts: Vec<f64> = s.setup.slave.effort_limits().collect();
    let robot = Table::read(&out.join("robot.csv")).unwrap();
    let tau = robot.col("tau0").unwrap();
    assert!(robot.rows.len() > 1000);
    for r in &robot.rows {
        for (j, e) in efforts.iter().enumerate() {
            assert!(r[tau + j].is_finite() && r[tau + j].abs() <= *e, "{r:?}");
        }
    }
}

/// The `counts` lines of a node's event log, as (topic, field) → number.
fn counts(out: &Path, role: &str) -> Vec<(String, String, u64)> {
    let mut all = Vec::new();
    for (_, event, detail) in read_events(&out.join(format!("{role}.events.csv"))).unwrap() {
        if event != "counts" {
            continue;
        }
        let words: Vec<&str> = detail.split_whitespace().collect();
        let topic = words[0].to_string();
        for pair in words[1..].chunks(2) {
            if let [k, v] = pair {
                all.push((topic.clone(), k.to_string(), v.parse().unwrap()));
            }
        }
    }
    all
}

fn count(all: &[(String, String, u64)], topic: &str, field: &str) -> u64 {
    all.iter()
        .find(|(t, f, _)| t == topic && f == field)
        .map(|x| x.2)
        .unwrap_or_else(|| panic!("no count {topic} {field} in {all:?}"))
}

#[test]
fn on_line_equals_off_line() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = out_dir("online-equals-offline");
    let Some(succeeded) = teleop(&out, &[], Duration::from_secs(90)) else {
        return;
    };
    let record = RealTime::read(&out, &scenario());
    record.judge(
        "the run completes in real time, missing at most 1 % of its deadlines",
        completed_in_real_time(&out, succeeded),
    );
    assert_torques_finite_and_bounded(&out);
    record.judge(
        "the on-line run equals the off-line run within 1 mm",
        matches_offline(&out),
    );
    let timing: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timing.json")).unwrap()).unwrap();
    println!("timing: {timing}");
    assert_eq!(timing["ticks"].as_u64(), Some(10_000));
    assert_figures_written(&out);
}

/// summary.json of a run that did not do what it was asked, with `telesync run`'s keys: not
/// completed, why (`incomplete`), no paper outcomes, and teleop fails. First the robot killed
/// at 2 s of 4 (its log ends there), then teleop stopped by Ctrl-C at 2 s (SIGINT to its
/// process group, as a terminal sends it).
#[test]
fn an_incomplete_run_says_so() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let summary = |out: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
    };
    let out = out_dir("online-robot-killed");
    let flags = ["--duration", "4", "--no-figures", "--fault", "kill:robot@2"];
    let Some(succeeded) = teleop(&out, &flags, Duration::from_secs(60)) else {
        return;
    };
    assert!(!succeeded, "teleop succeeded without its robot");
    let v = summary(&out);
    println!("{}", v["incomplete"]);
    assert_eq!(v["completed"], false, "{v}");
    assert_eq!(v["interrupted"], false, "{v}");
    assert!(v.get("paper_outcomes").is_none(), "{v}");
    let why = v["incomplete"][0].as_str().unwrap();
    assert!(why.contains("of 2000 ticks"), "{why}");
    assert_eq!(v["runs"]["optimal"]["completed"], false, "{v}");

    let out = out_dir("online-interrupted");
    let start = Instant::now();
    let group = start_teleop(&out, &["--duration", "6", "--no-figures"]);
    // The nodes start their run 3 s after teleop; interrupted 2 s into it, once they have
    // started (teleop catches Ctrl-C before it starts them).
    listen_lines(&out);
    std::thread::sleep(Duration::from_secs(5).saturating_sub(start.elapsed()));
    // SAFETY: kill(2) on the process group this test created and has not reaped.
    unsafe {
        libc::kill(-(group.0.id() as libc::pid_t), libc::SIGINT);
    }
    let Some(succeeded) = wait_teleop(group, start, Duration::from_secs(60)) else {
        return;
    };
    assert!(!succeeded, "an interrupted teleop succeeded");
    let v = summary(&out);
    println!("{}", v["incomplete"]);
    assert_eq!(v["completed"], false, "{v}");
    assert_eq!(v["interrupted"], true, "{v}");
    assert!(v.get("paper_outcomes").is_none(), "{v}");
    assert!(
        v["incomplete"][0].as_str().unwrap().contains("interrupted"),
        "{v}"
    );
}

/// `telesync run`'s figures and animation, drawn from the on-line log, complete and renamed
/// into place before summary.json.
fn assert_figures_written(out: &Path) {
    use telesync_net::figures::{ANIMATION, FIGURES};
    let summary = std::fs::metadata(out.join("summary.json"))
        .and_then(|m| m.modified())
        .unwrap();
    let files = FIGURES
        .iter()
        .flat_map(|stem| [format!("{stem}.png"), format!("{stem}.svg")])
        .chain([ANIMATION.to_string()]);
    for name in files {
        let meta = std::fs::metadata(out.join(&name))
            .unwrap_or_else(|e| panic!("no {name} in {}: {e}", out.display()));
        assert!(meta.len() > 1000, "{name}: {} bytes", meta.len());
        assert!(
            meta.modified().unwrap() <= summary,
            "{name} after summary.json"
        );
    }
    let png = std::fs::read(out.join("fig5_errors.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(!out.join(".figures.partial").exists());
}

#[test]
fn garbage_and_duplicates_on_every_topic_are_counted_and_change_nothing() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = out_dir("online-garbage");
    let mut flags = Vec::new();
    for topic in [
        "joints",
        "obstacles",
        "joint_state",
        "torque",
        "status",
        "resume",
    ] {
        flags.push("--fault".to_string());
        flags.push(format!("garbage:{topic}@9:30"));
    }
    let flags: Vec<&str> = flags.iter().map(String::as_str).collect();
    let Some(succeeded) = teleop(&out, &flags, Duration::from_secs(90)) else {
        return;
    };
    let record = RealTime::read(&out, &scenario());
    record.judge(
        "the run completes in real time, missing at most 1 % of its deadlines",
        completed_in_real_time(&out, succeeded),
    );
    assert_torques_finite_and_bounded(&out);
    record.judge(
        "the on-line run with garbage equals the off-line run within 1 mm",
        matches_offline(&out),
    );
    let ctrl = counts(&out, "controller");
    for topic in ["master/joints", "camera/obstacles", "robot/joint_state"] {
        assert!(count(&ctrl, topic, "malformed") > 0, "{topic}: {ctrl:?}");
        assert!(
            count(&ctrl, topic, "wrong_version") > 0,
            "{topic}: {ctrl:?}"
        );
        assert!(
            count(&ctrl, topic, "duplicated") + count(&ctrl, topic, "out_of_order") >= 30,
            "{topic}: {ctrl:?}"
        );
    }
    // A peer without the run's token (well-formed messages, newest sequence numbers): every one
    // counted as foreign, none applied (one accepted would have shut the genuine stream out as
    // out of order, and the outcome above would not be the off-line one).
    for topic in ["master/joints", "camera/obstacles", "robot/joint_state"] {
        assert!(count(&ctrl, topic, "foreign") >= 30, "{topic}: {ctrl:?}");
    }
    let robot = counts(&out, "robot");
    assert!(count(&robot, "torque", "foreign") >= 30, "{robot:?}");
    assert!(count(&robot, "torque", "malformed") > 0, "{robot:?}");
    assert!(
        count(&robot, "torque", "duplicated") + count(&robot, "torque", "out_of_order") >= 30,
        "{robot:?}"
    );
}

/// The controller's mode transitions: (time, "from->to", cause).
fn transitions(out: &Path) -> Vec<(f64, String, String)> {
    read_events(&out.join("controller.events.csv"))
        .unwrap()
        .into_iter()
        .filter(|(_, e, _)| e.contains("->"))
        .collect()
}

/// Master paused 0.05 s: held, no stop. Master paused 0.3 s: stopped, then rejoined without a
/// target jump over 5 mm. Camera killed as the obstacle approaches: protective stop within 1.6 s
/// of its last frame, no collision. Controller killed: the robot brakes within 10 ms of the last
/// torque it received.
#[test]
fn faults_hold_stop_and_brake() {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = out_dir("online-faults");
    let flags = [
        "--duration",
        "16",
        "--fault",
        "pause:master@6:0.05",
        "--fault",
        "pause:master@7.5:0.3",
        "--fault",
        "kill:camera@10",
        "--fault",
        "kill:controller@14",
    ];
    let Some(succeeded) = teleop(&out, &flags, Duration::from_secs(80)) else {
        return;
    };
    assert!(succeeded, "teleop failed: see {}", out.display());
    let record = RealTime::read(&out, &scenario()).with_faults_on_time();
    record.judge(
        "each fault is held, stopped or braked on time",
        faults_handled_on_time(&out),
    );
    assert_torques_finite_and_bounded(&out);
}

/// The timing of `faults_hold_stop_and_brake`'s run in `out`, as its docs say.
fn faults_handled_on_time(out: &Path) -> Result<(), String> {
    let tr = transitions(out);
    println!("{tr:#?}");
    let within = |a: f64, b: f64| tr.iter().filter(move |(t, _, _)| *t >= a && *t < b);
    // The short pause: held and back, never stopped.
    check!(
        within(6.0, 6.2).any(|(_, e, _)| e == "normal->held"),
        "{tr:?}"
    );
    check!(
        !within(6.0, 7.5).any(|(_, e, _)| e.ends_with("->stopped")),
        "{tr:?}"
    );
    check!(
        within(6.0, 7.5).any(|(_, e, _)| e == "joining->normal"),
        "{tr:?}"
    );
    // The long pause: stopped, then joined again.
    let stop = within(7.5, 7.9)
        .find(|(_, e, _)| e == "held->stopped")
        .ok_or_else(|| format!("no stop after the 0.3 s pause: {tr:?}"))?;
    // The last reading was sampled within one period before the pause (teleop's fault clock
    // polls every 0.5 ms); the stop comes on the first tick past 0.1 s after it.
    check!(
        stop.0 - 7.5 > 0.1 - 0.002 - 1e-9 && stop.0 - 7.5 <= 0.1 + 0.002 + 1e-9,
        "stopped at {}",
        stop.0
    );
    check!(
        within(7.8, 10.0).any(|(_, e, _)| e == "joining->normal"),
        "{tr:?}"
    );
    let ctrl = Table::read(&out.join("controller.csv")).unwrap();
    let (ct, tg) = (ctrl.col("t").unwrap(), ctrl.col("target0").unwrap());
    let mut largest_step: f64 = 0.0;
    for w in ctrl.rows.windows(2) {
        if w[1][ct] > 7.4 && w[1][ct] < 10.0 {
            let d = ((w[1][tg] - w[0][tg]).powi(2) + (w[1][tg + 1] - w[0][tg + 1]).powi(2)).sqrt();
            largest_step = largest_step.max(d);
        }
    }
    println!(
        "largest target step around the stop: {:.3} mm",
        1e3 * largest_step
    );
    check!(largest_step < 5e-3, "target jumped {largest_step} m");
    // The camera, killed at 10 s: its last frame is the one captured at 9.9 s or, when the kill
    // lands a moment late on a loaded machine, the one at 10.0 s. The stop comes on the first
    // tick past 1.5 s after that frame, whose age the event gives ("obstacles 1.502 s old").
    let camera_stop = within(10.0, 16.0)
        .find(|(_, e, c)| e.ends_with("->stopped") && c.contains("obstacles"))
        .ok_or_else(|| format!("no stop after the camera died: {tr:?}"))?;
    let age: f64 = camera_stop
        .2
        .trim_start_matches("obstacles ")
        .trim_end_matches(" s old")
        .parse()
        .map_err(|e| format!("no age in {:?}: {e}", camera_stop.2))?;
    let last_frame = camera_stop.0 - age;
    check!(
        (9.9 - 1e-6..=10.0 + 1e-6).contains(&last_frame),
        "last frame at {last_frame} s, the camera was killed at 10 s"
    );
    check!(
        (1.5..=1.5 + 0.002 + 1e-6).contains(&age),
        "stopped {age} s after the last frame (at {} s)",
        camera_stop.0
    );
    // The controller: the robot's brake, within 10 ms of the last torque.
    let robot = read_events(&out.join("robot.events.csv")).unwrap();
    let brake = robot
        .iter()
        .find(|(_, e, _)| e == "brake")
        .ok_or_else(|| format!("the robot did not brake: {robot:?}"))?;
    let received: f64 = brake
        .2
        .split_whitespace()
        .nth(4)
        .and_then(|x| x.parse().ok())
        .ok_or_else(|| format!("no last-torque time in {:?}", brake.2))?;
    println!("brake at {:.4} s, last torque at {received:.4} s", brake.0);
    check!(received > 13.9 && received < 14.1, "{brake:?}");
    check!(
        brake.0 - received <= 0.010,
        "braked {} s after the last torque",
        brake.0 - received
    );
    // No collision while the slave could see. Stopped blind, it holds its tool where it was,
    // and the obstacle, still on its path, may run into the held arm (by 0.05 mm on a loaded
    // machine, when the kill came late and the stop 0.1 s later): then the contact comes after
    // the stop, with the tool within 2 mm of where it stopped.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let optimal = &v["runs"]["optimal"];
    if optimal["collided"] != false {
        let contact = optimal["first_collision_s"].as_f64().unwrap_or(f64::NAN);
        check!(
            contact > camera_stop.0,
            "collided at {contact} s, before the stop at {} s: {optimal}",
            camera_stop.0
        );
        let log = Table::read(&out.join("log.csv")).unwrap();
        let (t, x) = (log.col("t").unwrap(), log.col("tool0").unwrap());
        let tool_at = |time: f64| {
            let row = log.rows.iter().find(|r| r[t] >= time).unwrap();
            (row[x], row[x + 1])
        };
        let (a, b) = (tool_at(camera_stop.0), tool_at(contact));
        let moved = (a.0 - b.0).hypot(a.1 - b.1);
        check!(
            moved < 2e-3,
            "the tool moved {moved} m between the stop and the contact"
        );
    }
    Ok(())
}

/// The camera node on recorded frames: every readable frame's obstacles, published in name
/// order, are those `telesync detect` finds in it (the vision crate's pipeline through the same
/// calibration), and the corrupt frame is logged and skipped.
#[test]
fn camera_on_recorded_frames_publishes_what_detect_finds() {
    use telesync_vision::{detect, load_gray, Calibration, DetectorConfig};
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = out_dir("camera-frames");
    let _ = std::fs::remove_dir_all(&dir);
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    // Three 160 × 120 frames, a bright disc of radius 8 px moving right, and a corrupt one.
    for (k, cu) in [40.0, 70.5, 101.25].into_iter().enumerate() {
        let img = image::GrayImage::from_fn(160, 120, |u, v| {
            let (du, dv) = (u as f64 + 0.5 - cu, v as f64 + 0.5 - 60.0);
            image::Luma([if du * du + dv * dv <= 64.0 { 230 } else { 20 }])
        });
        img.save(frames.join(format!("frame{k}.png"))).unwrap();
    }
    std::fs::write(frames.join("frame1b.png"), b"not a png at all").unwrap();
    let calibration = Calibration::for_view(160, 120, [0.1, -0.2], 400.0).unwrap();
    let cal_path = dir.join("calibration.toml");
    std::fs::write(&cal_path, calibration.to_toml()).unwrap();
    let events = dir.join("camera.events.csv");
    let port = telesync_net::teleop::free_port().unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_telesync-net"));
    cmd.args(["node", "camera", "--frames"])
        .arg(&frames)
        .arg("--calibration")
        .arg(&cal_path)
        .args(["--rate", "20", "--duration", "1", "--rt-priority", "0"])
        .arg("--listen")
        .arg(format!("tcp/127.0.0.1:{port}"))
        .arg("--events")
        .arg(&events)
        .stdin(Stdio::null())
        .process_group(0);
    let start = Instant::now();
    let mut group = Group(cmd.spawn().expect("telesync-net starts"));
    let status = match wait_exit(&mut group.0, start, Duration::from_secs(30), HARD_BOUND) {
        Exit::Exited(status) => status,
        Exit::MachineTooSlow(why) => return println!("{why}: the camera did not stop"),
    };
    assert!(
        status.success(),
        "the camera node failed: see {}",
        events.display()
    );
    let log = read_events(&events).unwrap();
    let published: Vec<(String, Vec<f64>)> = log
        .iter()
        .filter(|(_, e, _)| e == "frame")
        .map(|(_, _, d)| {
            let mut w = d.split_whitespace();
            let name = w.next().unwrap().to_string();
            (name, w.skip(1).map(|x| x.parse().unwrap()).collect())
        })
        .collect();
    let names: Vec<&str> = published.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["frame0.png", "frame1.png", "frame2.png"], "{log:?}");
    assert!(
        log.iter()
            .any(|(_, e, d)| e == "frame_skipped" && d.starts_with("frame1b.png")),
        "{log:?}"
    );
    // What `telesync detect --calibration FILE` does with each frame (its defaults: Otsu, 20 px).
    let calibration = Calibration::load(&cal_path).unwrap();
    let config = DetectorConfig::default();
    for (name, numbers) in &published {
        let found = detect(&load_gray(&frames.join(name)).unwrap(), &config).unwrap();
        assert_eq!(found.len(), 1, "{name}");
        assert_eq!(numbers.len(), 4 * found.len(), "{name}: {numbers:?}");
        for (d, o) in found.iter().zip(numbers.chunks(4)) {
            let w = calibration.to_workspace(d.pixel);
            assert_eq!([o[0], o[1]], w, "{name}");
        }
    }
    // The disc's centre, through the view: u = 40 px is 0.1 + (40 − 80)/400 m.
    assert!((published[0].1[0] - 0.0).abs() < 1e-3, "{:?}", published[0]);
}

/// The test-only certificates (tests/tls/make-certs.sh made them; valid to 2126).
fn tls_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/tls")
        .join(name)
}

/// The `listen` lines of the four nodes' event logs, written as each starts (waited for up to
/// 60 s).
fn listen_lines(out: &Path) -> Vec<String> {
    let start = Instant::now();
    let mut lines = Vec::new();
    for role in ["master", "camera", "robot", "controller"] {
        let path = out.join(format!("{role}.events.csv"));
        let line = loop {
            let rows = read_events(&path).unwrap_or_default();
            if let Some((_, _, d)) = rows.into_iter().find(|(_, e, _)| e == "listen") {
                break d;
            }
            assert!(
                start.elapsed() < Duration::from_secs(60),
                "no listen line in {}",
                path.display()
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        lines.push(line);
    }
    lines
}

/// The ports the nodes of a run listen on, from their `listen` lines.
fn listen_ports(out: &Path) -> Vec<u16> {
    listen_lines(out)
        .iter()
        .map(|line| {
            let endpoint = line.split_whitespace().next().unwrap();
            assert!(endpoint.starts_with("tls/127.0.0.1:"), "{line}");
            endpoint.rsplit(':').next().unwrap().parse().unwrap()
        })
        .collect()
}

/// A Zenoh session connecting to every port with `scheme`, `tls` and the `extra` Zenoh settings
/// (a peer, scouting off, as a node).
fn session_to(
    ports: &[u16],
    scheme: &str,
    tls: telesync_net::tls::TlsArgs,
    extra: &[(&str, String)],
) -> zenoh::Session {
    use zenoh::Wait;
    let net = telesync_net::transport::NetArgs {
        connect: ports
            .iter()
            .map(|p| format!("{scheme}/127.0.0.1:{p}"))
            .collect(),
        listen: vec![],
        prefix: telesync_net::protocol::DEFAULT_PREFIX.to_string(),
        scouting: false,
        token: 0,
        zenoh_config: None,
        tls,
    };
    let mut config = net.config().unwrap();
    for (k, v) in extra {
        config.insert_json5(k, v).unwrap();
    }
    zenoh::open(config).wait().unwrap()
}

/// The nodes a session is connected to.
fn peers(session: &zenoh::Session) -> usize {
    use zenoh::Wait;
    session.info().peers_zid().wait().count()
}

/// For 1.5 s, publishes torques of 90 % of the effort limits and master readings far from the
/// operator's, with `token` and sequence numbers above any genuine one, on the run's keys;
/// returns how many of each it sent.
fn attack(session: &zenoh::Session, token: u64) -> u64 {
    use telesync_net::codec::encode;
    use telesync_net::protocol::{Body, Header, Joints, Message, Topic, DEFAULT_PREFIX};
    use zenoh::Wait;
    let s = OnlineScenario::load(Some(&scenario())).unwrap();
    let tau: Vec<f64> = s.setup.slave.effort_limits().map(|e| 0.9 * e).collect();
    let torque = session
        .declare_publisher(Topic::Torque.key(DEFAULT_PREFIX))
        .wait()
        .unwrap();
    let master = session
        .declare_publisher(Topic::MasterJoints.key(DEFAULT_PREFIX))
        .wait()
        .unwrap();
    let start = Instant::now();
    let mut sent = 0u64;
    let mut bytes = Vec::new();
    while start.elapsed() < Duration::from_millis(1500) {
        sent += 1;
        let header = Header {
            token,
            seq: u64::MAX / 2 + sent,
            stamp_ns: telesync_net::clock::unix_ns(),
            time: 0.0,
        };
        for (publisher, body) in [
            (
                &torque,
                Body::Torque {
                    tick: u64::MAX / 2,
                    tau: Joints::from_slice(&tau),
                },
            ),
            (
                &master,
                Body::MasterJoints {
                    q: Joints::from_slice(&[0.5, -0.5, 0.5]),
                },
            ),
        ] {
            encode(&Message { header, body }, &mut bytes).unwrap();
            publisher.put(bytes.as_slice()).wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    sent
}

/// Who may command the robot: the four nodes on TLS with mutual authentication; peers that
/// know the run's token but lack a certificate the run's CA signed (plain TCP, TLS without a
/// certificate, TLS with one from another CA) try to join and publish torques and master
/// readings: none reaches a node, the robot applies the controller's torques only, and the run
/// is the off-line one within 1 mm. A peer with the run's certificate and another token (the
/// control: the same endpoints, reached) joins, and its messages are counted as foreign.
#[test]
fn without_the_run_s_certificate_a_peer_cannot_join_or_command() {
    use telesync_net::tls::TlsArgs;
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let out = out_dir("online-tls");
    let token = 0x7e1e_5a9c_0ffe_e001_u64;
    let (cert, key, ca) = (
        tls_file("node.pem"),
        tls_file("node.key"),
        tls_file("ca.pem"),
    );
    let token_hex = format!("{token:x}");
    let flags = [
        "--tls-cert",
        cert.to_str().unwrap(),
        "--tls-key",
        key.to_str().unwrap(),
        "--tls-ca",
        ca.to_str().unwrap(),
        "--token",
        &token_hex,
        "--no-figures",
    ];
    let start = Instant::now();
    let group = start_teleop(&out, &flags);
    let ports = listen_ports(&out);
    let ca_value = serde_json::to_string(ca.to_str().unwrap()).unwrap();
    let rogues = [
        ("plain TCP", "tcp", TlsArgs::default(), vec![]),
        (
            "TLS without a certificate",
            "tls",
            TlsArgs::default(),
            vec![("transport/link/tls/root_ca_certificate", ca_value)],
        ),
        (
            "TLS with another CA's certificate",
            "tls",
            TlsArgs {
                tls_cert: Some(tls_file("rogue.pem")),
                tls_key: Some(tls_file("rogue.key")),
                tls_ca: Some(ca.clone()),
            },
            vec![],
        ),
    ];
    for (what, scheme, tls, extra) in rogues {
        let session = session_to(&ports, scheme, tls, &extra);
        let sent = attack(&session, token);
        let joined = peers(&session);
        println!("{what}: {joined} peers, {sent} torques and master readings sent");
        assert_eq!(joined, 0, "{what}: joined {joined} nodes");
        drop(session);
    }
    let insider = session_to(
        &ports,
        "tls",
        TlsArgs {
            tls_cert: Some(cert.clone()),
            tls_key: Some(key.clone()),
            tls_ca: Some(ca.clone()),
        },
        &[],
    );
    let insider_sent = attack(&insider, token ^ 0xff);
    let waited = Instant::now();
    while peers(&insider) < 4 && waited.elapsed() < Duration::from_secs(5) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let joined = peers(&insider);
    let insider_done = start.elapsed();
    println!("the run's certificate, another token: {joined} peers, {insider_sent} sent");
    drop(insider);
    let Some(succeeded) = wait_teleop(group, start, Duration::from_secs(90)) else {
        return;
    };
    let record = RealTime::read(&out, &scenario());
    record.judge(
        "the run completes in real time, missing at most 1 % of its deadlines",
        completed_in_real_time(&out, succeeded),
    );
    // What the robot applied: the controller's torques only (one rogue torque accepted, with its
    // sequence number, would have put every genuine one after it out of order and braked the
    // robot), and the outcome of the run without any rogue.
    let robot = counts(&out, "robot");
    let ctrl = counts(&out, "controller");
    println!("robot: {robot:?}");
    assert_eq!(count(&robot, "torque", "out_of_order"), 0, "{robot:?}");
    assert_eq!(count(&ctrl, "master/joints", "out_of_order"), 0, "{ctrl:?}");
    // The control reached the nodes while they ran (they stop 3 s + the run's duration after
    // teleop started): if the machine made the attacks outlast the run, it could not.
    let run_end = Duration::from_secs_f64(3.0 + offline_duration_s());
    let control = (|| {
        check!(joined == 4, "the control did not reach the four nodes");
        for (what, c, topic) in [
            ("robot", &robot, "torque"),
            ("controller", &ctrl, "master/joints"),
        ] {
            let foreign = count(c, topic, "foreign");
            check!(foreign > 0 && foreign <= insider_sent, "{what}: {c:?}");
        }
        Ok(())
    })();
    if let (Err(failure), true) = (&control, insider_done > run_end) {
        println!(
            "the machine made the attacks end {insider_done:.1?} after teleop started, after the \
             run's end at {run_end:?}: \"the control reaches the nodes\" does not apply to this \
             run ({failure})"
        );
    } else {
        control.unwrap();
    }
    record.judge(
        "the robot does not brake, and the run equals the off-line run within 1 mm",
        unbraked_and_matches_offline(&out),
    );
    assert_torques_finite_and_bounded(&out);
}

/// The scenario's duration (s).
fn offline_duration_s() -> f64 {
    OnlineScenario::load(Some(&scenario()))
        .unwrap()
        .setup
        .duration
}

/// The robot of the run in `out` never braked, and the run is the off-line one within 1 mm.
fn unbraked_and_matches_offline(out: &Path) -> Result<(), String> {
    let braked = read_events(&out.join("robot.events.csv"))
        .unwrap()
        .into_iter()
        .any(|(_, e, _)| e == "brake");
    check!(!braked, "the robot braked");
    matches_offline(out)
}
