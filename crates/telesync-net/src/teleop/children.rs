//! The four nodes as child processes: each started with its role's command line, signalled by
//! the fault schedule (SIGSTOP, SIGCONT, SIGKILL), and continued, killed and reaped on drop.

use std::process::{Child, Command, ExitStatus, Stdio};

use anyhow::{Context, Result};

use super::{Plan, TeleopArgs};
use crate::faults::{FaultKind, Role};
use crate::tls;

/// SCHED_FIFO priority of the camera node (the others take the default, 40).
pub const CAMERA_RT_PRIORITY: i32 = 10;

/// Sends a signal to a child (SIGSTOP, SIGCONT).
pub(super) fn signal(child: &Child, sig: libc::c_int) {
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
    /// Starts the four nodes: node i listens on `plan.ports[i]` and connects to those before it.
    pub(super) fn spawn(args: &TeleopArgs, plan: &Plan) -> Result<Self> {
        let mut nodes = Nodes(Vec::new());
        for (i, role) in Role::ALL.into_iter().enumerate() {
            let child = node_command(args, plan, i, role)
                .spawn()
                .with_context(|| format!("cannot start the {} node", role.name()))?;
            nodes.0.push(Node {
                role,
                child,
                status: None,
                killed_by_fault: false,
            });
        }
        Ok(nodes)
    }

    /// Continues, kills and reaps every child still running.
    pub(super) fn stop_all(&mut self) {
        for n in &mut self.0 {
            if n.status.is_none() {
                signal(&n.child, libc::SIGCONT);
                let _ = n.child.kill();
                n.status = n.child.wait().ok();
            }
        }
    }

    pub(super) fn get(&mut self, role: Role) -> &mut Node {
        self.0
            .iter_mut()
            .find(|n| n.role == role)
            .expect("every role is started")
    }

    /// Whether every child has exited (reaping those that have).
    pub(super) fn all_exited(&mut self) -> bool {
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

    /// Each node's role, exit code and whether a fault killed it.
    pub(super) fn exits(&self) -> Vec<(Role, Option<i32>, bool)> {
        self.0
            .iter()
            .map(|n| (n.role, n.status.and_then(|s| s.code()), n.killed_by_fault))
            .collect()
    }
}

/// The command line of node `i`, of `role`.
fn node_command(args: &TeleopArgs, plan: &Plan, i: usize, role: Role) -> Command {
    let scheme = tls::scheme(args.tls.enabled());
    let mut cmd = Command::new(&plan.exe);
    cmd.arg("node").arg(role.name());
    if let Some(s) = &args.scenario {
        cmd.arg(s);
    }
    cmd.arg("--listen")
        .arg(format!("{scheme}/127.0.0.1:{}", plan.ports[i]));
    for p in &plan.ports[..i] {
        cmd.arg("--connect").arg(format!("{scheme}/127.0.0.1:{p}"));
    }
    cmd.args(args.tls.to_args());
    if let Some(c) = &args.zenoh_config {
        cmd.arg("--zenoh-config").arg(c);
    }
    cmd.arg("--token").arg(format!("{:x}", plan.token));
    cmd.arg("--start-unix-ns").arg(plan.start_ns.to_string());
    cmd.arg("--events")
        .arg(args.out.join(format!("{}.events.csv", role.name())));
    cmd.arg("--duration").arg(plan.duration.to_string());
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
    cmd
}
