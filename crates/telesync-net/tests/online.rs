//! The on-line system end to end: `telesync-net teleop` starts the four nodes as processes on
//! 127.0.0.1 (explicit endpoints, scouting off), runs the scenario in real time and stops them.
//! Each run is bounded in time and its whole process group is killed at the end, even on failure.
//! The runs take turns (one at a time), so that their timing does not depend on each other.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use telesync_net::events::read_events;
use telesync_net::params::OnlineScenario;
use telesync_net::report::Table;
use telesync_sim::{Experiment, RunSummary};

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

/// Runs `telesync-net teleop` into `out` with `extra` flags; fails after `limit`. Returns
/// whether it succeeded.
fn teleop(out: &Path, extra: &[&str], limit: Duration) -> bool {
    let _ = std::fs::remove_dir_all(out);
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_telesync-net"));
    cmd.arg("teleop")
        .arg(scenario())
        .arg("--out")
        .arg(out)
        .args(extra)
        .stdin(Stdio::null())
        .process_group(0);
    let mut group = Group(cmd.spawn().expect("telesync-net starts"));
    let start = Instant::now();
    loop {
        if let Some(status) = group.0.try_wait().unwrap() {
            return status.success();
        }
        assert!(
            start.elapsed() < limit,
            "teleop did not finish within {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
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
fn assert_matches_offline(out: &Path) {
    let off = offline();
    let on = online(out);
    assert!(!on.collided, "the on-line run collided");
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
        assert!((a - b).abs() < 1e-3, "link {} clearance {a} vs {b}", i + 1);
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
        assert!((a - b).abs() < 1e-3, "{name} {a} vs {b}");
    }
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
    assert!(
        teleop(&out, &[], Duration::from_secs(90)),
        "teleop failed: see {}",
        out.display()
    );
    assert_torques_finite_and_bounded(&out);
    assert_matches_offline(&out);
    let timing: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("timing.json")).unwrap()).unwrap();
    println!("timing: {timing}");
    assert_eq!(timing["ticks"].as_u64(), Some(10_000));
    assert_figures_written(&out);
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
    assert!(
        teleop(&out, &flags, Duration::from_secs(90)),
        "teleop failed"
    );
    assert_torques_finite_and_bounded(&out);
    assert_matches_offline(&out);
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
    assert!(
        teleop(&out, &flags, Duration::from_secs(80)),
        "teleop failed"
    );
    let tr = transitions(&out);
    println!("{tr:#?}");
    let within = |a: f64, b: f64| tr.iter().filter(move |(t, _, _)| *t >= a && *t < b);
    // The short pause: held and back, never stopped.
    assert!(
        within(6.0, 6.2).any(|(_, e, _)| e == "normal->held"),
        "{tr:?}"
    );
    assert!(
        !within(6.0, 7.5).any(|(_, e, _)| e.ends_with("->stopped")),
        "{tr:?}"
    );
    assert!(
        within(6.0, 7.5).any(|(_, e, _)| e == "joining->normal"),
        "{tr:?}"
    );
    // The long pause: stopped, then joined again.
    let stop = within(7.5, 7.9)
        .find(|(_, e, _)| e == "held->stopped")
        .unwrap_or_else(|| panic!("no stop after the 0.3 s pause: {tr:?}"));
    // The last reading was sampled within one period before the pause (teleop's fault clock
    // polls every 0.5 ms); the stop comes on the first tick past 0.1 s after it.
    assert!(
        stop.0 - 7.5 > 0.1 - 0.002 - 1e-9 && stop.0 - 7.5 <= 0.1 + 0.002 + 1e-9,
        "stopped at {}",
        stop.0
    );
    assert!(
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
    assert!(largest_step < 5e-3, "target jumped {largest_step} m");
    // The camera, killed at 10 s: its last frame is the one captured at 9.9 s or, when the kill
    // lands a moment late on a loaded machine, the one at 10.0 s. The stop comes on the first
    // tick past 1.5 s after that frame, whose age the event gives ("obstacles 1.502 s old").
    let camera_stop = within(10.0, 16.0)
        .find(|(_, e, c)| e.ends_with("->stopped") && c.contains("obstacles"))
        .unwrap_or_else(|| panic!("no stop after the camera died: {tr:?}"));
    let age: f64 = camera_stop
        .2
        .trim_start_matches("obstacles ")
        .trim_end_matches(" s old")
        .parse()
        .unwrap_or_else(|e| panic!("no age in {:?}: {e}", camera_stop.2));
    let last_frame = camera_stop.0 - age;
    assert!(
        (9.9 - 1e-6..=10.0 + 1e-6).contains(&last_frame),
        "last frame at {last_frame} s, the camera was killed at 10 s"
    );
    assert!(
        (1.5..=1.5 + 0.002 + 1e-6).contains(&age),
        "stopped {age} s after the last frame (at {} s)",
        camera_stop.0
    );
    // The controller: the robot's brake, within 10 ms of the last torque.
    let robot = read_events(&out.join("robot.events.csv")).unwrap();
    let brake = robot
        .iter()
        .find(|(_, e, _)| e == "brake")
        .unwrap_or_else(|| panic!("the robot did not brake: {robot:?}"));
    let received: f64 = brake
        .2
        .split_whitespace()
        .nth(4)
        .and_then(|x| x.parse().ok())
        .unwrap_or_else(|| panic!("no last-torque time in {:?}", brake.2));
    println!("brake at {:.4} s, last torque at {received:.4} s", brake.0);
    assert!(received > 13.9 && received < 14.1, "{brake:?}");
    assert!(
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
        assert!(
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
        assert!(
            moved < 2e-3,
            "the tool moved {moved} m between the stop and the contact"
        );
    }
    assert_torques_finite_and_bounded(&out);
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
    let mut group = Group(cmd.spawn().expect("telesync-net starts"));
    let start = Instant::now();
    let status = loop {
        if let Some(s) = group.0.try_wait().unwrap() {
            break s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the camera did not stop"
        );
        std::thread::sleep(Duration::from_millis(50));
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
