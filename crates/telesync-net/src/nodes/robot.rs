//! The robot node: the simulated slave standing in for a hardware driver. Each cycle k (period
//! h) it publishes the encoder readings and the joint velocities, waits [`COMMAND_WAIT`]·h for
//! the torque computed from them, and applies the newest torque it holds over the period.
//!
//! Brakes: the robot starts braked and releases on the first valid torque. Afterwards, if the
//! torque it holds would be older than `command_timeout_s` by the end of the cycle, it brakes
//! (q held, q̇ = 0, as holding brakes lock the joints), logs it and stays braked until a
//! `resume` message of this run arrives.
//!
//! The command's age is counted in the robot's own cycles: a torque received in cycle r is
//! (k + 1 − r)·h old by the end of cycle k, so a stall of the whole machine does not age it
//! while a silent controller does. After a stall every wait starts from when the robot got
//! there; each cycle's lateness is in the log (`late_us`), the count of cycles over a period
//! late in the event log. A torque of the wrong size, beyond the effort limits, or from a peer
//! without the run's token is counted and never applied.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, Result};
use telesync_sim::scenario::ExperimentSetup;
use telesync_sim::sensors::Encoders;
use telesync_sim::Plant;
use zenoh::Session;

use super::{NodeArgs, NodeContext};
use crate::clock::RunClock;
use crate::events::EventLog;
use crate::protocol::{Body, Joints, Topic};
use crate::transport::{Outbox, Receiver};

/// Fraction of the period the robot waits for the torque of the state it just published.
pub const COMMAND_WAIT: f64 = 0.6;

/// Why a torque was refused, or `None` to apply it.
pub fn check_torque(tau: &[f64], efforts: &[f64]) -> Option<String> {
    if tau.len() != efforts.len() {
        return Some(format!(
            "{} torques for {} joints",
            tau.len(),
            efforts.len()
        ));
    }
    for (j, (t, e)) in tau.iter().zip(efforts).enumerate() {
        if !(t.abs() <= *e) {
            return Some(format!("torque {t} at joint {j} beyond its limit {e}"));
        }
    }
    None
}

pub fn run(args: &NodeArgs) -> Result<()> {
    let mut ctx = NodeContext::start("robot", args)?;
    let setup = &ctx.scenario.setup;
    let n = setup.slave.dof();
    let h = setup.params.period;
    let session = args.net.open()?;
    let mut ports = Ports::open(&session, args)?;
    let mut log = CycleLog::create(args.log.as_deref(), n)?;
    let e = &setup.encoders;
    let mut robot = Robot {
        setup,
        // The simulated slave, with the scenario's model errors when it has them.
        plant: Plant::new(setup.simulated_slave().clone(), &setup.slave_q0),
        encoders: Encoders::new(n, e.counts_per_rev, e.noise_rad, e.seed),
        command: Command {
            efforts: setup.slave.effort_limits().collect(),
            tau: vec![0.0; n],
            tick: None,
            refused: 0,
        },
        brakes: Brakes {
            timeout_cycles: ctx.scenario.online.command_timeout_s / h,
            last_command: None,
            braked: true,
            latched: false,
        },
        late_cycles: 0,
    };
    for k in 0..ctx.ticks {
        robot.cycle(k, &ctx.clock, &mut ctx.events, &mut ports, &mut log)?;
    }
    log.flush()?;
    let c = ports.torque_in.inbox.counts;
    ctx.events.event(
        ctx.clock.time(),
        "counts",
        &format!(
            "torque accepted {} malformed {} wrong_version {} foreign {} duplicated {} out_of_order {} refused {}",
            c.accepted, c.malformed, c.wrong_version, c.foreign, c.duplicated, c.out_of_order, robot.command.refused
        ),
    );
    ctx.events.event(
        ctx.clock.time(),
        "cycles",
        &format!("late_over_one_period {}", robot.late_cycles),
    );
    ctx.events.event(ctx.clock.time(), "end", "");
    Ok(())
}

/// The node's publisher and subscribers.
struct Ports {
    state_out: Outbox,
    torque_in: Receiver,
    resume_in: Receiver,
}

impl Ports {
    fn open(session: &Session, args: &NodeArgs) -> Result<Self> {
        let net = &args.net;
        let mut state_out = Outbox::new(session, &net.prefix, Topic::JointState, net.token)?;
        state_out.mute = args.mute.clone();
        Ok(Self {
            state_out,
            torque_in: Receiver::new(session, &net.prefix, Topic::Torque, net.token)?,
            resume_in: Receiver::new(session, &net.prefix, Topic::Resume, net.token)?,
        })
    }
}

/// The torque the robot applies, and the count of those refused.
struct Command {
    /// Effort limits (N·m), per joint.
    efforts: Vec<f64>,
    tau: Vec<f64>,
    /// The tick of the joint state `tau` was computed from.
    tick: Option<u64>,
    refused: u64,
}

/// The brakes' state and the command watchdog.
struct Brakes {
    /// The longest a torque may be held, in cycles.
    timeout_cycles: f64,
    /// The cycle in which the last valid torque came.
    last_command: Option<u64>,
    braked: bool,
    /// Braked by the watchdog, until a resume message.
    latched: bool,
}

/// The robot's state from one cycle to the next.
struct Robot<'s> {
    setup: &'s ExperimentSetup,
    plant: Plant,
    encoders: Encoders,
    command: Command,
    brakes: Brakes,
    late_cycles: u64,
}

impl Robot<'_> {
    /// Cycle k: publish the state, receive the torque, resume, watch the torque's age, log, and
    /// advance the plant (or hold it braked).
    fn cycle(
        &mut self,
        k: u64,
        clock: &RunClock,
        events: &mut EventLog,
        ports: &mut Ports,
        log: &mut CycleLog,
    ) -> Result<()> {
        let h = self.setup.params.period;
        let t = k as f64 * h;
        let late = clock.sleep_until(t);
        if late > h {
            self.late_cycles += 1;
        }
        let put_us = self.publish(k, t, events, &mut ports.state_out);
        // The torque of this tick, or any newer one held meanwhile.
        let deadline = clock.wait_deadline(t, COMMAND_WAIT * h);
        while let Some(m) = ports.torque_in.next_before(deadline) {
            if let Body::Torque { tick, tau } = m.body {
                if self.take_torque(k, tick, tau.as_slice(), clock, events) {
                    break;
                }
            }
        }
        if ports.resume_in.latest().is_some() && self.brakes.latched {
            // The brake is released by the next valid torque.
            self.brakes.latched = false;
            events.event(clock.time(), "resume", "resume message");
        }
        self.watch(k, t, events);
        log.row(&CycleRow {
            t,
            k,
            plant: &self.plant,
            tau: &self.command.tau,
            braked: self.brakes.braked,
            lag: self.command.tick.map_or(-1, |c| k as i64 - c as i64),
            late,
            put_us,
        })?;
        if self.brakes.braked {
            self.plant.v.fill(0.0);
        } else if let Err(e) = self
            .plant
            .advance(&self.command.tau, h, self.setup.substeps)
        {
            events.event(t, "plant_failed", &e.to_string());
            anyhow::bail!("the plant failed at t = {t:.3} s: {e}");
        }
        Ok(())
    }

    /// Publishes the encoders' reading and the joint velocities; how long the publication took
    /// (µs).
    fn publish(&mut self, k: u64, t: f64, events: &mut EventLog, state_out: &mut Outbox) -> f64 {
        let q = self.encoders.read(&self.plant.q);
        let body = Body::JointState {
            tick: k,
            q: Joints::from_slice(q),
            v: Joints::from_slice(self.plant.v.as_slice()),
        };
        if let Err(e) = state_out.send(t, body) {
            events.event(t, "send_failed", &format!("{e:#}"));
        }
        (crate::clock::unix_ns() - state_out.stamp_ns) as f64 / 1e3
    }

    /// A torque of the state of tick `tick` received in cycle `k`: applied unless refused, and
    /// the first releases the brakes unless the watchdog latched them. Whether the wait is over
    /// (the torque is of this cycle's state or a newer one).
    fn take_torque(
        &mut self,
        k: u64,
        tick: u64,
        tau: &[f64],
        clock: &RunClock,
        events: &mut EventLog,
    ) -> bool {
        let c = &mut self.command;
        if let Some(why) = check_torque(tau, &c.efforts) {
            c.refused += 1;
            events.event(clock.time(), "torque_refused", &why);
            return false;
        }
        c.tau.copy_from_slice(tau);
        c.tick = Some(tick);
        let b = &mut self.brakes;
        b.last_command = Some(k);
        if b.braked && !b.latched {
            b.braked = false;
            events.event(clock.time(), "brakes_released", "first torque");
        }
        tick >= k
    }

    /// The watchdog at cycle k: brakes (latched) if the torque held would be older than the
    /// timeout by the end of the cycle.
    fn watch(&mut self, k: u64, t: f64, events: &mut EventLog) {
        let h = self.setup.params.period;
        let b = &mut self.brakes;
        if let Some(r) = b.last_command {
            let age_cycles = (k + 1 - r) as f64;
            let age_at_period_end = age_cycles * h;
            let received = r as f64 * h;
            if !b.braked && age_cycles > b.timeout_cycles + 1e-9 {
                b.braked = true;
                b.latched = true;
                events.event(
                    t,
                    "brake",
                    &format!(
                        "last torque received at {received:.6} s would be {:.1} ms old; latched until resume",
                        1e3 * age_at_period_end
                    ),
                );
            }
        }
    }
}

/// One row of the robot's log.
struct CycleRow<'a> {
    t: f64,
    k: u64,
    plant: &'a Plant,
    tau: &'a [f64],
    braked: bool,
    /// How many ticks older than this cycle's state the torque applied is (−1 before any).
    lag: i64,
    /// How late the cycle woke (s), and how long the state's publication took (µs).
    late: f64,
    put_us: f64,
}

/// The robot's per-cycle log (`--log`, CSV), or nothing without it.
struct CycleLog(Option<BufWriter<File>>);

impl CycleLog {
    /// Creates the log at `path` with its header for `n` joints.
    fn create(path: Option<&Path>, n: usize) -> Result<Self> {
        let mut log = match path {
            Some(p) => Some(BufWriter::new(
                File::create(p).with_context(|| format!("cannot create {}", p.display()))?,
            )),
            None => None,
        };
        if let Some(f) = &mut log {
            let names = |s: &str| {
                (0..n)
                    .map(|i| format!("{s}{i}"))
                    .collect::<Vec<_>>()
                    .join(",")
            };
            writeln!(
                f,
                "t,tick,{},{},{},braked,command_tick,late_us,put_us",
                names("q"),
                names("v"),
                names("tau")
            )?;
        }
        Ok(Self(log))
    }

    fn row(&mut self, r: &CycleRow) -> Result<()> {
        let Some(f) = &mut self.0 else {
            return Ok(());
        };
        let row = r
            .plant
            .q
            .iter()
            .chain(r.plant.v.iter())
            .chain(r.tau.iter())
            .map(|x| format!("{x:.9e}"))
            .collect::<Vec<_>>()
            .join(",");
        writeln!(
            f,
            "{:.6},{},{row},{},{},{:.1},{:.1}",
            r.t,
            r.k,
            r.braked as u8,
            r.lag,
            r.late * 1e6,
            r.put_us
        )?;
        Ok(())
    }

    fn flush(&mut self) -> Result<()> {
        if let Some(f) = &mut self.0 {
            f.flush()?;
        }
        Ok(())
    }
}
