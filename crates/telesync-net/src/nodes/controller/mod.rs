//! The controller node: at each control tick (an absolute deadline on the monotonic clock) it
//! receives the robot's joint state of that tick, takes the newest master reading and obstacle
//! frame, lets the [`Supervisor`] choose the target, steps the controller, and sends the torque
//! and its status.
//!
//! It never computes with a joint state older than one period (by the robot's time-stamp): such
//! a tick, or one whose state does not come, is counted late and sends nothing, so the robot's
//! own watchdog decides what happens (`cadence`). The master's and the camera's ages are on
//! the samples' clock: the joint state's sample time minus the reading's (or the frame's capture
//! time), so that a stall of the whole machine, after which every node catches up, ages
//! nothing, while a silent master or camera does (`inputs`). A failed step or an unsent torque
//! is an event and sends nothing more that tick. At the end the event log gets each topic's
//! receive counts and the late, stale and failed ticks.

mod cadence;
mod inputs;
mod log;

use std::time::Instant;

use anyhow::Result;
use clap::Args;
use telesync_core::control::{
    ControlInput, MasterTarget, ObstacleObservation, SlaveController, StepReport, TaskTarget,
};
use telesync_core::kinematics::forward_kinematics;
use telesync_core::RobotData;
use telesync_sim::methods::{self, Method};
use telesync_sim::scenario::ExperimentSetup;
use zenoh::Session;

use super::{NodeArgs, NodeContext};
use crate::clock::unix_ns;
use crate::events::EventLog;
use crate::protocol::{Body, Joints, Mode, Topic};
use crate::supervisor::{Inputs, Supervisor, Transition};
use crate::transport::{Outbox, Receiver};
use cadence::{Cadence, TakenState};
use inputs::Latest;
use log::{TickLog, TickTimes};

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
    let master = MasterTarget::new(Box::new(setup.master), params);
    // The scenario's method with its safety layer, as `telesync run` builds it.
    let method = if args.pid_only {
        Method::PidOnly
    } else {
        setup.method
    };
    let controller = methods::build(method, setup.slave.clone(), params, &setup.safety_params())?;
    ctx.events.event(
        ctx.clock.time(),
        "method",
        &format!("{} ({})", method, controller.name()),
    );
    let data = RobotData::<f64>::new(&setup.slave);
    let session = args.node.net.open()?;
    let mut ports = Ports::open(&session, &args.node)?;
    let mut log = TickLog::create(args.node.log.as_deref(), n, m)?;
    let mut control = Loop {
        targeting: Targeting {
            setup: &setup,
            master,
            supervisor: Supervisor::new(online, m),
            transitions: Vec::with_capacity(4),
            data,
        },
        stepper: Stepper {
            controller,
            failed: 0,
        },
        latest: Latest::new(h, setup.camera.latency_s),
        cadence: Cadence::new(h),
    };
    while control.cadence.next_k < ctx.ticks {
        control.tick(&mut ctx, &mut ports, &mut log)?;
    }
    log.flush()?;
    control.report_counts(&mut ctx, &ports);
    Ok(())
}

/// The node's publishers and subscribers.
struct Ports {
    torque_out: Outbox,
    status_out: Outbox,
    state_in: Receiver,
    master_in: Receiver,
    obstacle_in: Receiver,
}

impl Ports {
    fn open(session: &Session, args: &NodeArgs) -> Result<Self> {
        let net = &args.net;
        let mut torque_out = Outbox::new(session, &net.prefix, Topic::Torque, net.token)?;
        torque_out.mute = args.mute.clone();
        Ok(Self {
            torque_out,
            status_out: Outbox::new(session, &net.prefix, Topic::Status, net.token)?,
            state_in: Receiver::new(session, &net.prefix, Topic::JointState, net.token)?,
            master_in: Receiver::new(session, &net.prefix, Topic::MasterJoints, net.token)?,
            obstacle_in: Receiver::new(session, &net.prefix, Topic::Obstacles, net.token)?,
        })
    }

    /// Sends the torque of `report` for `state`, then the tick's status; the state-to-sent
    /// latency (ns), or `None` when the torque was not sent.
    fn send(
        &mut self,
        state: &TakenState,
        report: &StepReport,
        mode: Mode,
        events: &mut EventLog,
    ) -> Option<i64> {
        let (time, tick) = (state.header.time, state.tick);
        let sent = self.torque_out.send(
            time,
            Body::Torque {
                tick,
                tau: Joints::from_slice(report.tau.as_slice()),
            },
        );
        let latency_ns = unix_ns() - state.header.stamp_ns;
        if let Err(e) = sent {
            events.event(time, "torque_not_sent", &format!("{e:#}"));
            return None;
        }
        let min_clearance = report
            .clearance
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let _ = self.status_out.send(
            time,
            Body::Status {
                tick,
                mode,
                error_norm: report.error_norm,
                min_clearance,
                objective: report.objective,
            },
        );
        Some(latency_ns)
    }
}

/// The supervisor's choice of target, from the slave's tool and the master's reading.
struct Targeting<'s> {
    setup: &'s ExperimentSetup,
    master: MasterTarget,
    supervisor: Supervisor,
    transitions: Vec<Transition>,
    data: RobotData<f64>,
}

impl Targeting<'_> {
    /// The target for joints `q` sampled at `time` (s); the supervisor's transitions are events.
    fn target(
        &mut self,
        time: f64,
        q: &Joints,
        latest: &Latest,
        events: &mut EventLog,
    ) -> TaskTarget {
        let params = &self.setup.params;
        forward_kinematics(&self.setup.slave, &mut self.data, q.as_slice());
        let mut tool = [0.0; 3];
        for (i, a) in params.task_axes.iter().enumerate() {
            tool[i] = self.data.tool_position[*a];
        }
        let master_target = match &latest.master_q {
            Some((mq, _)) => self
                .master
                .target(time, mq)
                .unwrap_or(TaskTarget::still(tool)),
            None => TaskTarget::still(tool),
        };
        // Ages on the samples' clock: how long before this joint state the inputs were sampled
        // (since the start when none has come).
        let inputs = Inputs {
            dt: params.period,
            master_age: latest.master_q.map_or(f64::INFINITY, |(_, mt)| time - mt),
            master_seen: latest.master_q.is_some(),
            obstacle_age: time - latest.obstacles_time.unwrap_or(0.0),
            master_target,
            tool,
        };
        self.transitions.clear();
        let target = self.supervisor.update(&inputs, &mut self.transitions);
        for tr in &self.transitions {
            let what = if tr.from == tr.to {
                "obstacles".to_string()
            } else {
                format!("{}->{}", tr.from.name(), tr.to.name())
            };
            events.event(time, &what, &tr.cause);
        }
        target
    }
}

/// The controller, and the count of its failed steps.
struct Stepper {
    controller: Box<dyn SlaveController>,
    failed: u64,
}

impl Stepper {
    /// One step on `state` towards `target`, and its time (ns); a failed step is an event and
    /// gives `None`.
    fn step(
        &mut self,
        state: &TakenState,
        target: TaskTarget,
        obstacles: &[ObstacleObservation],
        events: &mut EventLog,
    ) -> Option<(&StepReport, i64)> {
        let time = state.header.time;
        let started = Instant::now();
        let result = self.controller.step(&ControlInput {
            time,
            q: state.q.as_slice(),
            v: state.v.as_slice(),
            target,
            obstacles,
        });
        let step_ns = started.elapsed().as_nanos() as i64;
        match result {
            Ok(report) => Some((report, step_ns)),
            Err(e) => {
                self.failed += 1;
                events.event(time, "step_failed", &e.to_string());
                None
            }
        }
    }
}

/// The node's state from one tick to the next.
struct Loop<'s> {
    targeting: Targeting<'s>,
    stepper: Stepper,
    latest: Latest,
    cadence: Cadence,
}

impl Loop<'_> {
    /// One control tick: receive the state and the inputs, choose the target, step, send, log.
    fn tick(&mut self, ctx: &mut NodeContext, ports: &mut Ports, log: &mut TickLog) -> Result<()> {
        let Some(state) = self
            .cadence
            .next_state(&ctx.clock, &mut ctx.events, &mut ports.state_in)
        else {
            return Ok(());
        };
        let time = state.header.time;
        self.latest.receive(
            time,
            state.spin_until,
            &ctx.clock,
            &mut ports.master_in,
            &mut ports.obstacle_in,
        );
        let target = self
            .targeting
            .target(time, &state.q, &self.latest, &mut ctx.events);
        let Some((report, step_ns)) =
            self.stepper
                .step(&state, target, &self.latest.obstacles, &mut ctx.events)
        else {
            return Ok(());
        };
        let mode = self.targeting.supervisor.mode();
        let Some(latency_ns) = ports.send(&state, report, mode, &mut ctx.events) else {
            return Ok(());
        };
        let stamp_ns = state.header.stamp_ns;
        let times = TickTimes {
            step_ns,
            latency_ns,
            wake_late_ns: (state.wake_late * 1e9) as i64,
            received_ns: state.received_ns - stamp_ns,
            taken_ns: state.taken_ns - stamp_ns,
            stamped_ns: ports.torque_out.stamp_ns - stamp_ns,
        };
        log.row(time, state.tick, mode, report, &times)
    }

    /// The end's events: each topic's receive counts, and the late, stale and failed ticks.
    fn report_counts(&self, ctx: &mut NodeContext, ports: &Ports) {
        let end = ctx.clock.time();
        for r in [&ports.state_in, &ports.master_in, &ports.obstacle_in] {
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
        let (c, failed) = (&self.cadence, self.stepper.failed);
        ctx.events.event(
            end,
            "ticks",
            &format!(
                "late {} stale_state {} failed {failed}",
                c.late_ticks, c.stale_states
            ),
        );
        ctx.events.event(end, "end", "");
    }
}
