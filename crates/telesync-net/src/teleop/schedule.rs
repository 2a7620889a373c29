//! The run in real time: the nodes watched until all have exited, each fault fired when the
//! scenario's clock reaches it (kill, pause then continue, garbage), and Ctrl-C caught so that
//! the nodes are stopped and what they logged is kept, marked interrupted.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use serde_json::json;

use super::children::{signal, Nodes};
use super::injector::Injector;
use super::{Plan, TeleopArgs};
use crate::clock::RunClock;
use crate::faults::{Fault, FaultKind, Role};

/// Set by Ctrl-C: teleop stops the nodes and writes what they logged, marked interrupted.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_ctrl_c(_: libc::c_int) {
    INTERRUPTED.store(true, Ordering::Relaxed);
}

/// Ctrl-C (SIGINT) sets [`INTERRUPTED`] instead of ending teleop at once. By hand with libc
/// (already a dependency for the nodes' signals): the `ctrlc` crate would change the features
/// of `nix` that Zenoh shares and rebuild Zenoh.
pub(super) fn catch_ctrl_c() {
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    let previous =
        unsafe { libc::signal(libc::SIGINT, on_ctrl_c as *const () as libc::sighandler_t) };
    if previous == libc::SIG_ERR {
        eprintln!("telesync-net: Ctrl-C will not stop the run cleanly");
    }
}

/// How the nodes' run went, seen from teleop.
pub(super) struct Watched {
    /// Each fault fired: `{"fault", "at_s"}`.
    pub injected: Vec<serde_json::Value>,
    /// Stopped by Ctrl-C before its end.
    pub interrupted: bool,
    /// Wall-clock seconds from when the nodes had started to when they had all stopped.
    pub wall_s: f64,
}

/// Waits for every node to exit, firing the faults on schedule; the nodes are killed past 10 s
/// after the run's end (an error) or on Ctrl-C.
pub(super) fn supervise(args: &TeleopArgs, plan: &Plan, nodes: &mut Nodes) -> Result<Watched> {
    let injector = Injector::for_faults(args, plan)?;
    let clock = RunClock::starting_at(plan.start_ns);
    let wall = Instant::now();
    let mut schedule = FaultSchedule::new(&args.faults, injector);
    // The nodes stop by themselves after the duration; past this they are killed.
    let limit = clock.instant(plan.duration + 10.0);
    let mut interrupted = false;
    while !nodes.all_exited() {
        if INTERRUPTED.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        if Instant::now() > limit {
            bail!("the nodes did not stop within 10 s of the run's end; they were killed");
        }
        schedule.fire_due(clock.time(), nodes)?;
        std::thread::sleep(Duration::from_micros(500));
    }
    let injected = schedule.finish();
    // Ctrl-C in a terminal stops the nodes too (the same process group), maybe first.
    interrupted |= INTERRUPTED.load(Ordering::Relaxed);
    if interrupted {
        // The nodes' logs end on whole rows: a partial last one is not read.
        nodes.stop_all();
    }
    Ok(Watched {
        injected,
        interrupted,
        wall_s: wall.elapsed().as_secs_f64(),
    })
}

/// A pending fault action.
enum Action {
    Fault(Fault),
    Continue(Role),
}

/// The faults still to fire, at their scenario times (s), and those fired.
struct FaultSchedule {
    pending: Vec<(f64, Action)>,
    injected: Vec<serde_json::Value>,
    injector: Option<Injector>,
}

impl FaultSchedule {
    fn new(faults: &[Fault], injector: Option<Injector>) -> Self {
        Self {
            pending: faults.iter().map(|f| (f.at, Action::Fault(*f))).collect(),
            injected: Vec::new(),
            injector,
        }
    }

    /// Fires every action due by scenario time `t`.
    fn fire_due(&mut self, t: f64, nodes: &mut Nodes) -> Result<()> {
        let mut i = 0;
        while i < self.pending.len() {
            if self.pending[i].0 > t {
                i += 1;
                continue;
            }
            let (_, action) = self.pending.swap_remove(i);
            match action {
                Action::Fault(f) => {
                    self.fire(f, nodes)?;
                    self.injected
                        .push(json!({"fault": f.to_string(), "at_s": t}));
                }
                Action::Continue(role) => signal(&nodes.get(role).child, libc::SIGCONT),
            }
        }
        Ok(())
    }

    fn fire(&mut self, f: Fault, nodes: &mut Nodes) -> Result<()> {
        match f.kind {
            FaultKind::Kill(role) => {
                let n = nodes.get(role);
                n.killed_by_fault = true;
                let _ = n.child.kill();
            }
            FaultKind::Pause(role, d) => {
                signal(&nodes.get(role).child, libc::SIGSTOP);
                self.pending.push((f.at + d, Action::Continue(role)));
            }
            FaultKind::Drop(..) => {}
            FaultKind::Garbage(topic, count) => {
                if let Some(inj) = &mut self.injector {
                    inj.garbage(topic, crate::protocol::DEFAULT_PREFIX, count)?;
                }
            }
        }
        Ok(())
    }

    /// The faults fired; the injector's session is closed.
    fn finish(self) -> Vec<serde_json::Value> {
        self.injected
    }
}
