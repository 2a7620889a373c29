//! `telesync-net`: telesync on-line. `telesync-net node ROLE …` runs one node;
//! `telesync-net teleop …` runs the four on loopback with the scenario in real time.

use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};
use telesync_net::nodes::{self, controller::ControllerArgs, master::MasterArgs, NodeArgs};
use telesync_net::protocol::{Body, Topic};
use telesync_net::teleop::{self, TeleopArgs};
use telesync_net::transport::{NetArgs, Outbox};

#[derive(Parser)]
#[command(
    name = "telesync-net",
    version,
    about = "telesync on-line: master, camera, controller and robot as Zenoh nodes in real time"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

// Parsed once per process: the size of the largest variant does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand)]
enum Command {
    /// Run one node.
    #[command(subcommand)]
    Node(Role),
    /// Start the four nodes on loopback, run the scenario in real time, write its results.
    Teleop(TeleopArgs),
    /// Release the robot's latched brake.
    Resume(NetArgs),
    /// The on-line loop's timing: teleop on loopback at the scenario's rate (the paper's 500 Hz)
    /// for 60 s, no faults; prints and writes timing.json with the machine's load.
    BenchTiming(BenchTimingArgs),
}

#[derive(clap::Args)]
struct BenchTimingArgs {
    /// Scenario TOML; the embedded paper experiment if omitted.
    scenario: Option<std::path::PathBuf>,
    /// Seconds of real time.
    #[arg(long, default_value_t = 60.0)]
    duration: f64,
    /// Output folder.
    #[arg(long, default_value = "out-bench-timing")]
    out: std::path::PathBuf,
    /// A Zenoh configuration file (JSON5) for every node's session.
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<std::path::PathBuf>,
    /// The nodes on TLS with mutual authentication (one identity for the four).
    #[command(flatten)]
    tls: telesync_net::tls::TlsArgs,
}

/// The 1, 5 and 15 minute load averages (Linux), or an empty string.
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

fn bench_timing(a: &BenchTimingArgs) -> Result<()> {
    let load_before = load_average();
    let args = TeleopArgs {
        scenario: a.scenario.clone(),
        out: a.out.clone(),
        faults: Vec::new(),
        pid_only: false,
        duration: Some(a.duration),
        no_figures: true,
        start_delay: 3.0,
        token: None,
        zenoh_config: a.zenoh_config.clone(),
        tls: a.tls.clone(),
    };
    let outcome = teleop::run(&args)?;
    let t = &outcome.results.timing;
    let load_after = load_average();
    println!(
        "{} ticks at {:.0} Hz over {:.0} s; load average before {load_before}, after {load_after}",
        t.ticks,
        1e6 / t.period_us,
        a.duration
    );
    println!(
        "period jitter (wake-up after the absolute deadline): p50 {:.1} µs, p99 {:.1} µs, max {:.0} µs",
        t.wake_late.p50_us, t.wake_late.p99_us, t.wake_late.max_us
    );
    println!(
        "missed deadlines: {} of {} ticks; joint state published → torque computed: p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs",
        t.missed_deadlines,
        t.ticks,
        t.state_to_torque.p50_us,
        t.state_to_torque.p99_us,
        t.state_to_torque.max_us
    );
    println!(
        "  of which state in Zenoh's callback p50 {:.0} µs, in the loop p50 {:.0} µs; torque sent p50 {:.0} µs, p99 {:.0} µs",
        t.state_received.p50_us,
        t.state_taken.p50_us,
        t.state_to_torque_sent.p50_us,
        t.state_to_torque_sent.p99_us
    );
    let path = a.out.join("bench-timing.json");
    let json = serde_json::json!({
        "timing": t,
        "load_average_before": load_before,
        "load_average_after": load_after,
    });
    telesync_net::report::write_atomic(&path, &serde_json::to_string_pretty(&json)?)?;
    println!("wrote {}", path.display());
    Ok(())
}

#[derive(Subcommand)]
enum Role {
    /// The master's joint readings at the control rate.
    Master(MasterArgs),
    /// Obstacle observations at the camera rate.
    Camera(nodes::camera::CameraArgs),
    /// The slave robot (the simulated plant).
    Robot(NodeArgs),
    /// The controller.
    Controller(ControllerArgs),
}

fn resume(net: &NetArgs) -> Result<()> {
    let session = net.open()?;
    // Give the session a moment to reach the robot before and after sending.
    std::thread::sleep(std::time::Duration::from_millis(500));
    let mut out = Outbox::new(&session, &net.prefix, Topic::Resume, net.token)?;
    out.send(0.0, Body::Resume)?;
    std::thread::sleep(std::time::Duration::from_millis(200));
    Ok(())
}

fn main() -> ExitCode {
    telesync_net::transport::tune_zenoh_runtime();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Node(Role::Master(a)) => nodes::master::run(&a),
        Command::Node(Role::Camera(a)) => nodes::camera::run(&a),
        Command::Node(Role::Robot(a)) => nodes::robot::run(&a),
        Command::Node(Role::Controller(a)) => nodes::controller::run(&a),
        Command::Teleop(a) => teleop::run(&a).map(|o| {
            let s = &o.results.summary;
            let t = &o.results.timing;
            println!(
                "{}: max error after {:.0} s {:.2} mm; min clearance per link (mm) [{}]; {}",
                a.out.display(),
                s.transient_s,
                1e3 * s.max_error_m_after_transient,
                s.min_clearance_m
                    .iter()
                    .map(|c| format!("{:+.1}", 1e3 * c))
                    .collect::<Vec<_>>()
                    .join(", "),
                if s.collided { "COLLISION" } else { "no collision" }
            );
            println!(
                "timing: wake-up lateness p99 {:.0} µs; state → torque p50 {:.0} µs p99 {:.0} µs; {} missed deadlines of {} ticks",
                t.wake_late.p99_us, t.state_to_torque.p50_us, t.state_to_torque.p99_us, t.missed_deadlines, t.ticks
            );
            println!(
                "wrote {}",
                o.results
                    .written
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }),
        Command::Resume(net) => resume(&net),
        Command::BenchTiming(a) => bench_timing(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("telesync-net: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
