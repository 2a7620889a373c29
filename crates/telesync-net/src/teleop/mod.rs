//! `telesync-net teleop`: the four nodes as child processes on loopback, the scenario in real
//! time, the faults injected on schedule, and the run's results.
//!
//! A run is its stages: `Plan` (scenario, output folder cleared of an earlier run's results,
//! ports, token, start time), spawn (`children`), supervise (the faults fired on the
//! scenario's clock until every node has exited, `schedule`; `injector` for garbage), then
//! collect and summarise (`outcome`: exits, the `online` section, the results of
//! [`crate::report`]). A node that fails by itself, or an incomplete run, is an error.
//!
//! The nodes form a full mesh of explicit `tcp/127.0.0.1:PORT` links (`tls/127.0.0.1:PORT` with
//! `--tls-cert/--tls-key/--tls-ca`; each listens on a free port and connects to those started
//! before it), with scouting off, and share one start time a few seconds ahead so that every
//! session is connected before t = 0. Every child is killed when teleop returns, on success,
//! error or panic alike; Ctrl-C stops them and keeps what they logged, marked interrupted.

mod children;
mod injector;
mod outcome;
mod schedule;

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use clap::Args;

pub use children::{Node, Nodes, CAMERA_RT_PRIORITY};

use crate::clock::unix_ns;
use crate::faults::{Fault, Role};
use crate::params::OnlineScenario;
use crate::report::RunResults;
use crate::tls::TlsArgs;

#[derive(Debug, Clone, Args)]
pub struct TeleopArgs {
    /// Scenario TOML; the embedded paper experiment if omitted.
    pub scenario: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "out-online")]
    pub out: PathBuf,
    /// A fault to inject: kill:ROLE@T, pause:ROLE@T:DURATION, drop:TOPIC@T:DURATION,
    /// garbage:TOPIC@T:COUNT; repeatable.
    #[arg(long = "fault", value_name = "SPEC")]
    pub faults: Vec<Fault>,
    /// The optimal term off (τ_O = 0), the PID-only baseline.
    #[arg(long)]
    pub pid_only: bool,
    /// Run for this many seconds instead of the scenario's duration.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Skip the figures.
    #[arg(long)]
    pub no_figures: bool,
    /// Seconds between starting the nodes and t = 0, for their sessions to connect.
    #[arg(long, default_value_t = 3.0, value_parser = parse_delay)]
    pub start_delay: f64,
    /// The run's session token (hex, not 0); default: 64 random bits drawn for this run.
    #[arg(long, value_parser = parse_run_token)]
    pub token: Option<u64>,
    /// A Zenoh configuration file (JSON5) for every node's session (as `node --zenoh-config`).
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// One TLS identity for the four nodes: with it they listen and connect on
    /// tls/127.0.0.1:PORT with mutual authentication (the certificate must name IP:127.0.0.1).
    #[command(flatten)]
    pub tls: TlsArgs,
}

fn parse_run_token(s: &str) -> Result<u64, String> {
    match crate::transport::parse_token(s)? {
        0 => Err("0 is the token of a node started without one: expected another".to_string()),
        t => Ok(t),
    }
}

fn parse_delay(s: &str) -> Result<f64, String> {
    let x: f64 = s.parse().map_err(|_| format!("{s:?} is not a number"))?;
    if !(x.is_finite() && (0.5..=60.0).contains(&x)) {
        return Err(format!("{x}: expected 0.5 to 60 s"));
    }
    Ok(x)
}

/// A free TCP port on 127.0.0.1 (bound once, then released for the node to take).
pub fn free_port() -> Result<u16> {
    let l = std::net::TcpListener::bind("127.0.0.1:0").context("no free port on 127.0.0.1")?;
    Ok(l.local_addr()?.port())
}

/// A fresh per-run token: 64 random bits from the operating system (never 0, the token of a
/// node started without one).
pub fn run_token() -> Result<u64> {
    let mut bytes = [0u8; 8];
    getrandom::getrandom(&mut bytes).map_err(|e| anyhow!("no random token: {e}"))?;
    Ok(u64::from_le_bytes(bytes) | 1)
}

/// What a teleop run returns.
pub struct TeleopOutcome {
    pub results: RunResults,
    pub exit: Vec<(Role, Option<i32>, bool)>,
}

/// The run's fixed facts, settled before any node starts.
struct Plan {
    scenario: OnlineScenario,
    /// Seconds of scenario time the nodes run, and the control ticks in it.
    duration: f64,
    ticks: u64,
    /// This executable, which the nodes run as `node ROLE`.
    exe: PathBuf,
    /// Node i listens on `ports[i]` (in [`Role::ALL`]'s order).
    ports: Vec<u16>,
    token: u64,
    /// UNIX time (ns) of t = 0.
    start_ns: i64,
}

impl Plan {
    /// Loads the scenario, clears the output folder of an earlier run's results, and draws the
    /// ports, the token and the start time.
    fn new(args: &TeleopArgs) -> Result<Self> {
        let scenario = OnlineScenario::load(args.scenario.as_deref())?;
        let setup = &scenario.setup;
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("cannot create the output folder {}", args.out.display()))?;
        remove_stale_outputs(&args.out)?;
        let duration = args.duration.unwrap_or(setup.duration);
        let ticks = (duration / setup.params.period).round() as u64;
        let exe = std::env::current_exe().context("cannot find the telesync-net executable")?;
        let ports: Vec<u16> = (0..4).map(|_| free_port()).collect::<Result<_>>()?;
        let token = match args.token {
            Some(t) => t,
            None => run_token()?,
        };
        let start_ns = unix_ns() + (args.start_delay * 1e9) as i64;
        Ok(Self {
            scenario,
            duration,
            ticks,
            exe,
            ports,
            token,
            start_ns,
        })
    }
}

/// A teleop run: spawn the nodes, inject the faults while they run, collect their exits, and
/// summarise their logs into the run's results.
pub fn run(args: &TeleopArgs) -> Result<TeleopOutcome> {
    let plan = Plan::new(args)?;
    schedule::catch_ctrl_c();
    let mut nodes = Nodes::spawn(args, &plan)?;
    let watched = schedule::supervise(args, &plan, &mut nodes)?;
    let exit = nodes.exits();
    outcome::check_exits(args, &exit, watched.interrupted)?;
    outcome::summarise(args, &plan, &watched, exit)
}

/// The path of a node's event log in a teleop output folder.
pub fn events_path(out: &Path, role: Role) -> PathBuf {
    out.join(format!("{}.events.csv", role.name()))
}

/// Removes the results an earlier run wrote into `out` (only the files teleop writes), so that a
/// run that fails leaves none that look like its own.
fn remove_stale_outputs(out: &Path) -> Result<()> {
    let results = [
        "summary.json",
        "summary.partial",
        "timing.json",
        "timing.partial",
        "log.csv",
        "log.partial",
    ];
    telesync_plot::remove_stale_outputs(
        out,
        telesync_plot::figure_files().chain(results.map(String::from)),
    )?;
    Ok(())
}
