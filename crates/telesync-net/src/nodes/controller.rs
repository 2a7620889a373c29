//! The controller node: at each control tick (an absolute deadline on the monotonic clock) it
//! waits for the robot's joint state of that tick, takes the newest master reading and obstacle
//! frame, lets the [`Supervisor`] choose the target, steps the controller and publishes the
//! torque and its status.
//!
//! It never computes with a joint state older than one period (by the robot's time-stamp): such
//! a tick, or one whose state does not come, is counted late and sends nothing, so the robot's
//! own watchdog decides what happens.
//!
//! The master's and the camera's ages are on the samples' clock: the joint state's sample time
//! minus the reading's (or the frame's capture time), so that a stall of the whole machine,
//! after which every node catches up, ages nothing, while a silent master or camera does. A
//! reading sampled after the state (a master ahead after a stall) waits for its own tick. After
//! a stall the waits start from when the loop got there, and a robot ahead is followed from its
//! tick on. A tick that finds the state of the tick before (it came after that tick's wait)
//! computes with it and then waits on for its own state, so that the loop does not stay a
//! period behind the robot.
//!
//! The wait for the state starts with a bounded spin ([`STATE_SPIN`], see [`crate::arrivals`]).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use nalgebra::Vector3;
use telesync_core::control::{ControlInput, MasterTarget, ObstacleObservation, TaskTarget};
use telesync_core::kinematics::forward_kinematics;
use telesync_core::RobotData;
use telesync_sim::methods::{self, Method};

use super::{NodeArgs, NodeContext};
use crate::clock::unix_ns;
use crate::protocol::{Body, Joints, Message, Topic};
use crate::supervisor::{Inputs, Supervisor, Transition};
use crate::transport::{Outbox, Receiver};

#[derive(Debug, Clone, Args)]
pub struct ControllerArgs {
    #[command(flatten)]
    pub node: NodeArgs,
    /// Run the PID-only baseline (τ_O = 0) instead of the scenario's method.
    #[arg(long)]
    pub pid_only: bool,
}

/// Fraction of the period the controller waits for the joint state of its tick.
pub const STATE_WAIT: f64 = 0.8;
/// Fraction of the period, from the tick, during which the controller polls for the joint state
/// (and then the master reading) instead of sleeping: the state arrives tens of µs after the
/// tick, and a sleeping thread is woken tens of µs late on a virtual machine (see
/// [`crate::arrivals`]). 0.15 of the 2 ms period is 300 µs of one core's time in 2 ms at most,
/// yielding to the other threads of its priority throughout.
pub const STATE_SPIN: f64 = 0.15;
/// Fraction of the period it waits, once the state is in, for the master reading sampled at the
/// same tick (the master and the robot are sampled at the same instants).
pub const MASTER_WAIT: f64 = 0.3;

pub fn run(args: &ControllerArgs) -> Result<()> {
    let mut ctx = NodeContext::start("controller", &args.node)?;
    let setup = ctx.scenario.setup.clone();
    let online = ctx.scenario.online;
    let n = setup.slave.dof();
    let params = &setup.params;
    let m = params.task_dim();
    let h = params.period;
    let axes = params.task_axes.clone();
    let mut master = MasterTarget::new(Box::new(setup.master), params);
    // The scenario's method with its safety layer, as `telesync run` builds it.
    let method = if args.pid_only {
        Method::PidOnly
    } else {
        setup.method
    };
    let mut controller =
        methods::build(method, setup.slave.clone(), params, &setup.safety_params())?;
    ctx.events.event(
        ctx.clock.time(),
        "method",
        &format!("{} ({})", method, controller.name()),
    );
    let mut data = RobotData::<f64>::new(&setup.slave);
    let net = &args.node.net;
    let session = net.open()?;
    let mut torque_out = Outbox::new(&session, &net.prefix, Topic::Torque, net.token)?;
    torque_out.mute = args.node.mute.clone();
    let mut status_out = Outbox::new(&session, &net.prefix, Topic::Status, net.token)?;
    let mut state_in = Receiver::new(&session, &net.prefix, Topic::JointState, net.token)?;
    let mut master_in = Receiver::new(&session, &net.prefix, Topic::MasterJoints, net.token)?;
    let mut obstacle_in = Receiver::new(&session, &net.prefix, Topic::Obstacles, net.token)?;
    let mut log = match &args.node.log {
        Some(p) => Some(BufWriter::new(
            File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
        )),
        None => None,
    };
    if let Some(f) = &mut log {
        let names = |s: &str, k: usize| (0..k).map(|i| format!("{s}{i}")).collect::<Vec<_>>();
        let mut header = vec!["t".to_string(), "tick".into(), "mode".into()];
        header.extend(names("target", m));
        header.extend(names("tool", m));
        header.extend(names("error", m));
        header.push("error_norm".into());
        header.extend(names("tau", n));
        header.extend(names("tau_o", n));
        for s in [
            "objective",
            "max_abs_sensitivity",
            "saturated",
            "clamped",
            "obstacles_used",
            "guarded",
            "tau_o_at_bound",
            "resets",
            "relaxed",
            "step_ns",
            "latency_ns",
            "wake_late_ns",
            "state_received_ns",
            "state_taken_ns",
            "torque_stamped_ns",
        ] {
            header.push(s.into());
        }
        writeln!(f, "{}", header.join(","))?;
    }
    let mut supervisor = Supervisor::new(online, m);
    let mut transitions: Vec<Transition> = Vec::with_capacity(4);
    // The master reading in use and one received ahead of the state being computed, each
    // (joints, sample time s); likewise the obstacle frame (its capture time).
    let mut master_q: Option<([f64; 3], f64)> = None;
    let mut master_ahead: Option<([f64; 3], f64)> = None;
    let mut obstacles: Vec<ObstacleObservation> = Vec::with_capacity(32);
    let mut obstacles_time: Option<f64> = None;
    let mut frame_ahead: Option<Message> = None;
    let camera_latency = setup.camera.latency_s;
    let mut late_ticks = 0u64;
    let mut stale_states = 0u64;
    let mut failed_steps = 0u64;
    let mut last_state_tick: Option<u64> = None;
    let mut next_k = 0u64;
    // This tick's wake-up lateness and waits, kept when it goes on waiting for its own state.
    let mut again: Option<(f64, Instant, Instant)> = None;
    while next_k < ctx.ticks {
        let k = next_k;
        next_k = k + 1;
        let t = k as f64 * h;
        // The next joint state (of this tick, or of an earlier one from a robot running late:
        // it is used if it is fresh); late, the wait starts now.
        let waiting_on = again.is_some();
        let (wake_late, deadline, spin_until) = match again.take() {
            Some(waits) => waits,
            None => (
                ctx.clock.sleep_until(t),
                ctx.clock.wait_deadline(t, STATE_WAIT * h),
                ctx.clock.wait_deadline(t, STATE_SPIN * h),
            ),
        };
        let is_new = |m: &Message| match m.body {
            Body::JointState { tick, .. } => last_state_tick.is_none_or(|last| tick > last),
            _ => false,
        };
        let age_ns = |m: &Message| unix_ns() - m.header.stamp_ns;
        let fresh = |m: &Message| age_ns(m) as f64 <= h * 1e9;
        // The newest state already in, if fresh; else the next one to come.
        let mut state = None;
        while let Some(msg) = state_in.try_next() {
            if is_new(&msg) {
                state = Some(msg);
            }
        }
        if let Some(old) = state.take_if(|m| !fresh(m)) {
            stale_states += 1;
            if stale_states == 1 || stale_states.is_power_of_two() {
                ctx.events.event(
                    t,
                    "stale_state",
                    &format!(
                        "joint state {:.3} ms old: not used; {stale_states} so far",
                        age_ns(&old) as f64 / 1e6
                    ),
                );
            }
        }
        if state.is_none() {
            while let Some(msg) = state_in.next_before_spinning(deadline, spin_until) {
                if is_new(&msg) && fresh(&msg) {
                    state = Some(msg);
                    break;
                }
            }
        }
        let taken_ns = unix_ns();
        let Some(state) = state else {
            if waiting_on {
                // This tick computed already; its own state, if it comes, is used next tick
                // (or counted late there).
                continue;
            }
            late_ticks += 1;
            if late_ticks == 1 || late_ticks.is_power_of_two() {
                ctx.events.event(
                    t,
                    "late_tick",
                    &format!("no fresh joint state; {late_ticks} late ticks so far"),
                );
            }
            continue;
        };
        let Body::JointState { tick, q, v } = state.body else {
            continue;
        };
        // A robot ahead of this loop (after a stall) is followed from its tick on. A state of an
        // earlier tick (one that came after its tick's wait) is used, and then this tick waits
        // on for its own state within the same deadline: else each tick would take the state
        // of the one before, a period old, from then on.
        next_k = next_k.max(tick + 1);
        if tick < k {
            next_k = k;
            again = Some((wake_late, deadline, spin_until));
        }
        if last_state_tick.is_some_and(|last| tick > last + 1) {
            late_ticks += tick - last_state_tick.unwrap_or(0) - 1;
        }
        last_state_tick = Some(tick);
        let time = state.header.time;
        // The master reading sampled with this state (the master and the robot sample at the
        // same instants): waited for briefly if it is on its way, never one sampled after it.
        let horizon = time + 0.5 * h;
        if let Some(a) = master_ahead.take() {
            if a.1 <= horizon {
                master_q = Some(a);
            } else {
                master_ahead = Some(a);
            }
        }
        if master_ahead.is_none() {
            let master_deadline = ctx.clock.wait_deadline(time, MASTER_WAIT * h);
            loop {
                let next = match master_q {
                    Some((_, mt)) if mt + 0.5 * h >= time => master_in.try_next(),
                    _ => master_in.next_before_spinning(master_deadline, spin_until),
                };
                let Some(msg) = next else { break };
                let Body::MasterJoints { q: mq } = msg.body else {
                    continue;
                };
                if mq.len() != 3 {
                    continue;
                }
                let mut a = [0.0; 3];
                a.copy_from_slice(mq.as_slice());
                if msg.header.time > horizon {
                    master_ahead = Some((a, msg.header.time));
                    break;
                }
                master_q = Some((a, msg.header.time));
            }
        }
        // The newest obstacle frame delivered by now (captured at least the camera's latency
        // before this state).
        loop {
            let msg = match frame_ahead.take() {
                Some(m) => m,
                None => match obstacle_in.try_next() {
                    Some(m) => m,
                    None => break,
                },
            };
            if msg.header.time + camera_latency > horizon {
                frame_ahead = Some(msg);
                break;
            }
            if let Body::Obstacles {
                count,
                obstacles: o,
            } = msg.body
            {
                obstacles.clear();
                obstacles.extend(o[..count].iter().map(|o| ObstacleObservation {
                    position: Vector3::from(o.position),
                    radius: o.radius,
                    stamp: msg.header.time,
                }));
                obstacles_time = Some(msg.header.time);
            }
        }
        // The supervisor's target.
        forward_kinematics(&setup.slave, &mut data, q.as_slice());
        let mut tool = [0.0; 3];
        for (i, a) in axes.iter().enumerate() {
            tool[i] = data.tool_position[*a];
        }
        let master_target = match &master_q {
            Some((mq, _)) => master.target(time, mq).unwrap_or(TaskTarget::still(tool)),
            None => TaskTarget::still(tool),
        };
        // Ages on the samples' clock: how long before this joint state the inputs were sampled
        // (since the start when none has come).
        let inputs = Inputs {
            dt: h,
            master_age: master_q.map_or(f64::INFINITY, |(_, mt)| time - mt),
            master_seen: master_q.is_some(),
            obstacle_age: time - obstacles_time.unwrap_or(0.0),
            master_target,
            tool,
        };
        transitions.clear();
        let target = supervisor.update(&inputs, &mut transitions);
        for tr in &transitions {
            let what = if tr.from == tr.to {
                "obstacles".to_string()
            } else {
                format!("{}->{}", tr.from.name(), tr.to.name())
            };
            ctx.events.event(time, &what, &tr.cause);
        }
        let stamp_ns = state.header.stamp_ns;
        let received_ns = state_in.received_ns;
        let started = Instant::now();
        let result = controller.step(&ControlInput {
            time,
            q: q.as_slice(),
            v: v.as_slice(),
            target,
            obstacles: &obstacles,
        });
        let step_ns = started.elapsed().as_nanos() as i64;
        let report = match result {
            Ok(r) => r,
            Err(e) => {
                failed_steps += 1;
                ctx.events.event(time, "step_failed", &e.to_string());
                continue;
            }
        };
        let sent = torque_out.send(
            time,
            Body::Torque {
                tick,
                tau: Joints::from_slice(report.tau.as_slice()),
            },
        );
        let latency_ns = unix_ns() - state.header.stamp_ns;
        if let Err(e) = sent {
            ctx.events.event(time, "torque_not_sent", &format!("{e:#}"));
            continue;
        }
        let min_clearance = report
            .clearance
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let _ = status_out.send(
            time,
            Body::Status {
                tick,
                mode: supervisor.mode(),
                error_norm: report.error_norm,
                min_clearance,
                objective: report.objective,
            },
        );
        if let Some(f) = &mut log {
            let mut row = format!("{time:.6},{tick},{}", supervisor.mode() as u8);
            let mut push = |x: f64| {
                use std::fmt::Write as _;
                let _ = write!(row, ",{x:.9e}");
            };
            report.target[..m].iter().for_each(|x| push(*x));
            report.tool[..m].iter().for_each(|x| push(*x));
            report.error[..m].iter().for_each(|x| push(*x));
            push(report.error_norm);
            report.tau.iter().for_each(|x| push(*x));
            report.tau_o.iter().for_each(|x| push(*x));
            push(report.objective);
            push(report.max_abs_sensitivity);
            writeln!(
                f,
                "{row},{},{},{},{},{},{},{},{step_ns},{latency_ns},{},{},{},{}",
                (report.saturated_joints > 0) as u8,
                report.sensitivity_clamped as u8,
                report.obstacles_used,
                report.guarded_joints,
                report.tau_o_at_bound,
                report.optimal_term_resets,
                report.constraints_relaxed as u8,
                (wake_late * 1e9) as i64,
                received_ns - stamp_ns,
                taken_ns - stamp_ns,
                torque_out.stamp_ns - stamp_ns,
            )?;
        }
    }
    if let Some(f) = &mut log {
        f.flush()?;
    }
    let end = ctx.clock.time();
    for r in [&state_in, &master_in, &obstacle_in] {
        let c = r.inbox.counts;
        ctx.events.event(
            end,
            "counts",
            &format!(
                "{} accepted {} malformed {} wrong_version {} foreign {} duplicated {} out_of_order {}",
                r.inbox.topic().suffix(),
                c.accepted, c.malformed, c.wrong_version, c.foreign, c.duplicated, c.out_of_order
            ),
        );
    }
    ctx.events.event(
        end,
        "ticks",
        &format!("late {late_ticks} stale_state {stale_states} failed {failed_steps}"),
    );
    ctx.events.event(end, "end", "");
    Ok(())
}
