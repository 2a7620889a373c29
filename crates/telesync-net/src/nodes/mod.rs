//! The four nodes, one process each: master, camera, robot, controller.
//!
//! Every node counts scenario time from the run's start (`--start-unix-ns`, or its own launch),
//! runs for the scenario's duration against absolute deadlines on the monotonic clock, writes its
//! event log, and stops by itself.

pub mod camera;
pub mod controller;
pub mod frames;
pub mod master;
pub mod robot;

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;

use crate::clock::RunClock;
use crate::events::EventLog;
use crate::params::OnlineScenario;
use crate::transport::NetArgs;

/// What every node takes.
#[derive(Debug, Clone, Args)]
pub struct NodeArgs {
    /// Scenario TOML; the embedded paper experiment if omitted.
    pub scenario: Option<PathBuf>,
    #[command(flatten)]
    pub net: NetArgs,
    /// UNIX time (ns) of the run's t = 0; default: when the node starts.
    #[arg(long)]
    pub start_unix_ns: Option<i64>,
    /// The event log (CSV); standard error if omitted.
    #[arg(long, value_name = "FILE")]
    pub events: Option<PathBuf>,
    /// The per-tick log (CSV), for the robot and the controller.
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Publish nothing from T for DURATION seconds (`T:DURATION`, scenario time); repeatable.
    #[arg(long = "mute", value_name = "T:DURATION", value_parser = parse_window)]
    pub mute: Vec<(f64, f64)>,
    /// Run for this many seconds instead of the scenario's duration.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Real-time (SCHED_FIFO) priority, 1-99, or 0 for ordinary scheduling.
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(i32).range(0..=99))]
    pub rt_priority: i32,
}

/// Longest run a node accepts (s): a day.
pub const MAX_DURATION_S: f64 = 86_400.0;

/// `T:DURATION` (s) as the window (T, T + DURATION).
pub fn parse_window(s: &str) -> Result<(f64, f64), String> {
    let (t, d) = s
        .split_once(':')
        .ok_or_else(|| format!("{s:?}: expected T:DURATION in seconds"))?;
    let t: f64 = t
        .parse()
        .map_err(|_| format!("{t:?}: expected a time (s)"))?;
    let d: f64 = d
        .parse()
        .map_err(|_| format!("{d:?}: expected a duration (s)"))?;
    if !(t.is_finite() && t >= 0.0 && d.is_finite() && d > 0.0 && t + d <= MAX_DURATION_S) {
        return Err(format!(
            "{s:?}: T ≥ 0 and DURATION > 0, ending within {MAX_DURATION_S} s"
        ));
    }
    Ok((t, t + d))
}

/// What a node has once started: its scenario, clock, event log and duration.
pub struct NodeContext {
    pub scenario: OnlineScenario,
    pub clock: RunClock,
    pub events: EventLog,
    /// Ticks of the control period to run.
    pub ticks: u64,
}

impl NodeContext {
    pub fn start(role: &'static str, args: &NodeArgs) -> Result<Self> {
        let scenario = OnlineScenario::load(args.scenario.as_deref())?;
        let duration = args.duration.unwrap_or(scenario.setup.duration);
        if !(duration > 0.0 && duration <= MAX_DURATION_S) {
            bail!("--duration {duration}: expected 0 < S ≤ {MAX_DURATION_S}");
        }
        let ticks = (duration / scenario.setup.params.period).round() as u64;
        let clock = match args.start_unix_ns {
            Some(ns) => RunClock::starting_at(ns),
            None => RunClock::now(),
        };
        let mut events = EventLog::create(role, args.events.as_deref())?;
        events.event(clock.time(), "start", &format!("{ticks} ticks"));
        let tls = if args.net.tls.enabled() {
            "mutual"
        } else {
            "off"
        };
        events.event(
            clock.time(),
            "listen",
            &format!("{} tls {tls}", args.net.listen_endpoints().join(" ")),
        );
        // Before the Zenoh session starts its threads, so that they inherit it.
        if args.rt_priority > 0 {
            match crate::clock::request_realtime(args.rt_priority) {
                Ok(()) => events.event(
                    clock.time(),
                    "realtime",
                    &format!("SCHED_FIFO priority {}", args.rt_priority),
                ),
                Err(why) => events.event(clock.time(), "no_realtime", &why),
            }
        }
        Ok(Self {
            scenario,
            clock,
            events,
            ticks,
        })
    }
}
