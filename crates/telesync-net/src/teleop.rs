//! `telesync-net teleop`: the four nodes as child processes on loopback, the scenario in real
//! time, the faults injected on schedule, and the run's results.
//!
//! The nodes form a full mesh of explicit `tcp/127.0.0.1:PORT` links (`tls/127.0.0.1:PORT` with
//! `--tls-cert/--tls-key/--tls-ca`; each listens on a free port and connects to those started
//! before it), with scouting off, and share one start time
//! a few seconds ahead so that every session is connected before t = 0. Every child is killed
//! when teleop returns, on success, error or panic alike.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use clap::Args;
use serde_json::json;
use zenoh::handlers::RingChannel;
use zenoh::Wait;

use crate::clock::{unix_ns, RunClock};
use crate::events::read_events;
use crate::faults::{Fault, FaultKind, Role};
use crate::params::OnlineScenario;
use crate::protocol::Topic;
use crate::report::{write_results, RunKind, RunResults, RunStatus};
use crate::tls::{self, TlsArgs};
use crate::transport::NetArgs;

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

/// Set by Ctrl-C: teleop stops the nodes and writes what they logged, marked interrupted.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_ctrl_c(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::Relaxed);
}

/// Ctrl-C (SIGINT) sets [`INTERRUPTED`] instead of ending teleop at once. By hand with libc
/// (already a dependency for the nodes' signals): the `ctrlc` crate would change the features
/// of `nix` that Zenoh shares and rebuild Zenoh.
fn catch_ctrl_c() {
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    let previous =
        unsafe { libc::signal(libc::SIGINT, on_ctrl_c as *const () as libc::sighandler_t) };
    if previous == libc::SIG_ERR {
        eprintln!("telesync-net: Ctrl-C will not stop the run cleanly");
    }
}

/// SCHED_FIFO priority of the camera node (the others take the default, 40).
pub const CAMERA_RT_PRIORITY: i32 = 10;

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

/// Sends a signal to a child (SIGSTOP, SIGCONT).
fn signal(child: &Child, sig: libc::c_int) {
    // SAFETY: kill(2) on a child's pid that has not been reaped yet (reaping happens only in
    // Nodes, after which no signal is sent).
    unsafe {
        libc::kill(child.id() as libc::pid_t, sig);
    }
}

/// One child node.
pub struct Node {
    pub role: Role,
    pub child: Child,
    pub status: Option<ExitStatus>,
    pub killed_by_fault: bool,
}

/// The children; every one still running is continued, killed and reaped on drop.
pub struct Nodes(pub Vec<Node>);

impl Drop for Nodes {
    fn drop(&mut self) {
        self.stop_all();
    }
}

impl Nodes {
    /// Continues, kills and reaps every child still running.
    fn stop_all(&mut self) {
        for n in &mut self.0 {
            if n.status.is_none() {
                signal(&n.child, libc::SIGCONT);
                let _ = n.child.kill();
                n.status = n.child.wait().ok();
            }
        }
    }

    fn get(&mut self, role: Role) -> &mut Node {
        self.0
            .iter_mut()
            .find(|n| n.role == role)
            .expect("every role is started")
    }

    /// Whether every child has exited (reaping those that have).
    fn all_exited(&mut self) -> bool {
        let mut all = true;
        for n in &mut self.0 {
            if n.status.is_none() {
                match n.child.try_wait() {
                    Ok(Some(s)) => n.status = Some(s),
                    _ => all = false,
                }
            }
        }
        all
    }
}

/// A pending fault action.
enum Action {
    Fault(Fault),
    Continue(Role),
}

/// A subscriber that keeps only the newest sample.
type Tap = zenoh::pubsub::Subscriber<zenoh::handlers::RingChannelHandler<zenoh::sample::Sample>>;

/// Publishes malformed messages and replays of genuine ones on a topic.
struct Injector {
    session: zenoh::Session,
    taps: Vec<(Topic, Tap)>,
    rng: u64,
}

impl Injector {
    fn new(
        ports: &[u16],
        prefix: &str,
        topics: &[Topic],
        seed: u64,
        tls_args: &TlsArgs,
        zenoh_config: Option<&Path>,
    ) -> Result<Self> {
        let scheme = tls::scheme(tls_args.enabled());
        let net = NetArgs {
            connect: ports
                .iter()
                .map(|p| format!("{scheme}/127.0.0.1:{p}"))
                .collect(),
            listen: vec![],
            prefix: prefix.to_string(),
            scouting: false,
            token: 0,
            zenoh_config: zenoh_config.map(Path::to_path_buf),
            tls: tls_args.clone(),
        };
        let session = net.open()?;
        let mut taps = Vec::new();
        for t in topics {
            let sub = session
                .declare_subscriber(t.key(prefix))
                .with(RingChannel::new(1))
                .wait()
                .map_err(|e| anyhow!("cannot tap {}: {e}", t.suffix()))?;
            taps.push((*t, sub));
        }
        Ok(Self {
            session,
            taps,
            rng: seed,
        })
    }

    fn next(&mut self) -> u64 {
        // xorshift64*: enough to scramble bytes.
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        self.rng.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// `count` malformed messages on `topic`, `count` well-formed ones with another token, then
    /// `count` replays of its last genuine message.
    fn garbage(&mut self, topic: Topic, prefix: &str, count: usize) -> Result<usize> {
        let key = topic.key(prefix);
        let mut sent = 0;
        let genuine = self
            .taps
            .iter()
            .find(|(t, _)| *t == topic)
            .and_then(|(_, s)| s.try_recv().ok().flatten())
            .map(|s| s.payload().to_bytes().into_owned());
        for i in 0..count {
            let mut bytes: Vec<u8> = match (&genuine, i % 3) {
                // A genuine message with one byte changed or cut short.
                (Some(g), 0) => {
                    let mut b = g.clone();
                    let at = (self.next() as usize) % b.len();
                    b[at] ^= 0x5a;
                    b
                }
                (Some(g), 1) => g[..(self.next() as usize) % g.len()].to_vec(),
                _ => {
                    let len = (self.next() % 200) as usize;
                    (0..len).map(|_| self.next() as u8).collect()
                }
            };
            if i % 7 == 3 && bytes.len() > 4 {
                // Another protocol version.
                bytes[2] = bytes[2].wrapping_add(1);
            }
            self.session
                .put(key.as_str(), bytes)
                .wait()
                .map_err(|e| anyhow!("cannot publish garbage: {e}"))?;
            sent += 1;
        }
        if let Some(g) = &genuine {
            // Well formed, newer, but without the run's token: what a rogue peer would send.
            let mut forged = g.clone();
            forged[8..16].copy_from_slice(&(self.next() | 2).to_le_bytes());
            forged[16..24].copy_from_slice(&u64::MAX.to_le_bytes());
            crate::codec::seal(&mut forged);
            for _ in 0..count {
                self.session
                    .put(key.as_str(), forged.clone())
                    .wait()
                    .map_err(|e| anyhow!("cannot publish a forged message: {e}"))?;
                sent += 1;
            }
        }
        if let Some(g) = genuine {
            for _ in 0..count {
                self.session
                    .put(key.as_str(), g.clone())
                    .wait()
                    .map_err(|e| anyhow!("cannot publish a duplicate: {e}"))?;
                sent += 1;
            }
        }
        Ok(sent)
    }
}

/// What a teleop run returns.
pub struct TeleopOutcome {
    pub results: RunResults,
    pub exit: Vec<(Role, Option<i32>, bool)>,
}

pub fn run(args: &TeleopArgs) -> Result<TeleopOutcome> {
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
    let scheme = tls::scheme(args.tls.enabled());
    let start_ns = unix_ns() + (args.start_delay * 1e9) as i64;
    let prefix = crate::protocol::DEFAULT_PREFIX;
    catch_ctrl_c();
    let mut nodes = Nodes(Vec::new());
    for (i, role) in Role::ALL.into_iter().enumerate() {
        let mut cmd = Command::new(&exe);
        cmd.arg("node").arg(role.name());
        if let Some(s) = &args.scenario {
            cmd.arg(s);
        }
        cmd.arg("--listen")
            .arg(format!("{scheme}/127.0.0.1:{}", ports[i]));
        for p in &ports[..i] {
            cmd.arg("--connect").arg(format!("{scheme}/127.0.0.1:{p}"));
        }
        cmd.args(args.tls.to_args());
        if let Some(c) = &args.zenoh_config {
            cmd.arg("--zenoh-config").arg(c);
        }
        cmd.arg("--token").arg(format!("{token:x}"));
        cmd.arg("--start-unix-ns").arg(start_ns.to_string());
        cmd.arg("--events")
            .arg(args.out.join(format!("{}.events.csv", role.name())));
        cmd.arg("--duration").arg(duration.to_string());
        if matches!(role, Role::Robot | Role::Controller) {
            cmd.arg("--log")
                .arg(args.out.join(format!("{}.csv", role.name())));
        }
        if role == Role::Camera {
            // Rendering a frame takes milliseconds: below the control path, so that it never
            // delays the robot's, the master's or the controller's cycle.
            cmd.arg("--rt-priority").arg(CAMERA_RT_PRIORITY.to_string());
        }
        if role == Role::Controller && args.pid_only {
            cmd.arg("--pid-only");
        }
        for f in &args.faults {
            if let FaultKind::Drop(topic, d) = f.kind {
                if Role::publisher_of(topic) == Some(role) {
                    cmd.arg("--mute").arg(format!("{}:{d}", f.at));
                }
            }
        }
        cmd.stdin(Stdio::null());
        let child = cmd
            .spawn()
            .with_context(|| format!("cannot start the {} node", role.name()))?;
        nodes.0.push(Node {
            role,
            child,
            status: None,
            killed_by_fault: false,
        });
    }
    let garbage_topics: Vec<Topic> = args
        .faults
        .iter()
        .filter_map(|f| match f.kind {
            FaultKind::Garbage(t, _) => Some(t),
            _ => None,
        })
        .collect();
    let mut injector = if garbage_topics.is_empty() {
        None
    } else {
        Some(Injector::new(
            &ports,
            prefix,
            &garbage_topics,
            token,
            &args.tls,
            args.zenoh_config.as_deref(),
        )?)
    };
    let clock = RunClock::starting_at(start_ns);
    let wall = Instant::now();
    let mut pending: Vec<(f64, Action)> = args
        .faults
        .iter()
        .map(|f| (f.at, Action::Fault(*f)))
        .collect();
    let mut injected = Vec::new();
    // The nodes stop by themselves after the duration; past this they are killed.
    let limit = clock.instant(duration + 10.0);
    let mut interrupted = false;
    while !nodes.all_exited() {
        if INTERRUPTED.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        if Instant::now() > limit {
            bail!("the nodes did not stop within 10 s of the run's end; they were killed");
        }
        let t = clock.time();
        let mut i = 0;
        while i < pending.len() {
            if pending[i].0 > t {
                i += 1;
                continue;
            }
            let (_, action) = pending.swap_remove(i);
            match action {
                Action::Fault(f) => {
                    match f.kind {
                        FaultKind::Kill(role) => {
                            let n = nodes.get(role);
                            n.killed_by_fault = true;
                            let _ = n.child.kill();
                        }
                        FaultKind::Pause(role, d) => {
                            signal(&nodes.get(role).child, libc::SIGSTOP);
                            pending.push((f.at + d, Action::Continue(role)));
                        }
                        FaultKind::Drop(..) => {}
                        FaultKind::Garbage(topic, count) => {
                            if let Some(inj) = &mut injector {
                                inj.garbage(topic, prefix, count)?;
                            }
                        }
                    }
                    injected.push(json!({"fault": f.to_string(), "at_s": t}));
                }
                Action::Continue(role) => signal(&nodes.get(role).child, libc::SIGCONT),
            }
        }
        std::thread::sleep(Duration::from_micros(500));
    }
    drop(injector);
    // Ctrl-C in a terminal stops the nodes too (the same process group), maybe first.
    interrupted |= INTERRUPTED.load(Ordering::Relaxed);
    if interrupted {
        // The nodes' logs end on whole rows: a partial last one is not read.
        nodes.stop_all();
    }
    let wall_s = wall.elapsed().as_secs_f64();
    let exit: Vec<(Role, Option<i32>, bool)> = nodes
        .0
        .iter()
        .map(|n| (n.role, n.status.and_then(|s| s.code()), n.killed_by_fault))
        .collect();
    for (role, code, killed) in &exit {
        if !interrupted && !killed && *code != Some(0) {
            bail!(
                "the {} node failed (exit {:?}); see {}",
                role.name(),
                code,
                args.out
                    .join(format!("{}.events.csv", role.name()))
                    .display()
            );
        }
    }
    let events = |role: Role| -> serde_json::Value {
        let path = args.out.join(format!("{}.events.csv", role.name()));
        match read_events(&path) {
            Ok(rows) => json!(rows
                .iter()
                .filter(|(_, e, _)| e != "start" && e != "end")
                .map(|(t, e, d)| json!({"t_s": t, "event": e, "detail": d}))
                .collect::<Vec<_>>()),
            Err(e) => json!(format!("{e:#}")),
        }
    };
    let robot_events = read_events(&events_path(&args.out, Role::Robot)).unwrap_or_default();
    let braked_at = robot_events
        .iter()
        .find(|(_, e, _)| e == "brake")
        .map(|(t, _, _)| *t);
    let online = json!({
        "faults": injected,
        "robot_braked_at_s": braked_at,
        "nodes": exit.iter().map(|(r, c, k)| json!({"role": r.name(), "exit_code": c, "killed_by_fault": k})).collect::<Vec<_>>(),
        "events": Role::ALL.iter().map(|r| (r.name().to_string(), events(*r))).collect::<serde_json::Map<_, _>>(),
    });
    let camera = if setup.camera.mode == "vision" {
        "vision"
    } else {
        "true_position"
    };
    let kind = if args.pid_only {
        RunKind::PidOnly
    } else {
        RunKind::Main(setup.method)
    };
    let mut status = RunStatus {
        interrupted,
        problems: Vec::new(),
    };
    if let (Some(t), true) = (braked_at, args.faults.is_empty()) {
        status.problems.push(format!(
            "the run did not keep real time: the robot braked at {t:.3} s on a late torque (see {})",
            events_path(&args.out, Role::Robot).display()
        ));
    }
    let controller_events =
        read_events(&events_path(&args.out, Role::Controller)).unwrap_or_default();
    let failed_steps: Vec<f64> = controller_events
        .iter()
        .filter(|(_, e, _)| e == "step_failed")
        .map(|(t, _, _)| *t)
        .collect();
    if let Some(first) = failed_steps.first() {
        status.problems.push(format!(
            "the controller's step failed on {} ticks, the first at t = {first:.3} s (see {})",
            failed_steps.len(),
            events_path(&args.out, Role::Controller).display()
        ));
    }
    let results = write_results(
        setup,
        &args.out,
        kind,
        !args.no_figures && !interrupted,
        camera,
        ticks,
        wall_s,
        online,
        status,
    )?;
    if !results.problems.is_empty() {
        bail!(
            "the run did not complete: {}; results in {}",
            results.problems.join("; "),
            args.out.display()
        );
    }
    Ok(TeleopOutcome { results, exit })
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
