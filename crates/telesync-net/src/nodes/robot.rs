//! The robot node: the simulated slave standing in for a hardware driver. Each control period it
//! publishes the encoder readings and the joint velocities, waits a fraction of the period for
//! the torque computed from them, and applies the newest torque it holds over the period.
//!
//! Brakes: the robot starts braked and releases on the first valid torque. Afterwards, if the
//! torque it holds would be older than `command_timeout_s` by the end of the next period, it
//! brakes (the joints are locked: q held, q̇ = 0, as a robot's holding brakes do), logs it and
//! stays braked until a `resume` message of this run arrives.
//!
//! The command's age is counted in the robot's own cycles, as a robot's controller counts lost
//! packets (Franka's FCI does): a torque received in cycle r is (k + 1 − r)·h old by the end of
//! cycle k. A stall of the whole machine (the robot's process included) therefore does not age
//! it, since the plant did not move either, while a silent controller does. After such a stall
//! every wait starts from when the robot actually got there, so the loop catches up in step with
//! the controller instead of running through its cycles without torques; each cycle's lateness
//! is in the log (`late_us`) and the count of cycles over a period late in the event log. A torque of the wrong size, beyond
//! the effort limits, or from a peer without the run's token is counted and never applied.

use std::fs::File;
use std::io::{BufWriter, Write};

use anyhow::{Context, Result};
use telesync_sim::sensors::Encoders;
use telesync_sim::Plant;

use super::{NodeArgs, NodeContext};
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
    let online = ctx.scenario.online;
    let n = setup.slave.dof();
    let h = setup.params.period;
    let efforts: Vec<f64> = setup.slave.effort_limits().collect();
    let session = args.net.open()?;
    let net = &args.net;
    let mut state_out = Outbox::new(&session, &net.prefix, Topic::JointState, net.token)?;
    state_out.mute = args.mute.clone();
    let mut torque_in = Receiver::new(&session, &net.prefix, Topic::Torque, net.token)?;
    let mut resume_in = Receiver::new(&session, &net.prefix, Topic::Resume, net.token)?;
    let mut log = match &args.log {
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
    // The simulated slave, with the scenario's model errors when it has them.
    let mut plant = Plant::new(setup.simulated_slave().clone(), &setup.slave_q0);
    let e = &setup.encoders;
    let mut encoders = Encoders::new(n, e.counts_per_rev, e.noise_rad, e.seed);
    let mut tau = vec![0.0; n];
    let mut command_tick: Option<u64> = None;
    // The cycle in which the last valid torque came.
    let mut last_command: Option<u64> = None;
    let timeout_cycles = online.command_timeout_s / h;
    let mut late_cycles = 0u64;
    let mut braked = true;
    let mut latched = false;
    let mut refused = 0u64;
    for k in 0..ctx.ticks {
        let t = k as f64 * h;
        let late = ctx.clock.sleep_until(t);
        if late > h {
            late_cycles += 1;
        }
        let q = encoders.read(&plant.q);
        let body = Body::JointState {
            tick: k,
            q: Joints::from_slice(q),
            v: Joints::from_slice(plant.v.as_slice()),
        };
        if let Err(e) = state_out.send(t, body) {
            ctx.events.event(t, "send_failed", &format!("{e:#}"));
        }
        let put_us = (crate::clock::unix_ns() - state_out.stamp_ns) as f64 / 1e3;
        // The torque of this tick, or any newer one held meanwhile.
        let deadline = ctx.clock.wait_deadline(t, COMMAND_WAIT * h);
        while let Some(m) = torque_in.next_before(deadline) {
            if let Body::Torque { tick, tau: command } = m.body {
                if let Some(why) = check_torque(command.as_slice(), &efforts) {
                    refused += 1;
                    ctx.events.event(ctx.clock.time(), "torque_refused", &why);
                    continue;
                }
                tau.copy_from_slice(command.as_slice());
                command_tick = Some(tick);
                last_command = Some(k);
                if braked && !latched {
                    braked = false;
                    ctx.events
                        .event(ctx.clock.time(), "brakes_released", "first torque");
                }
                if tick >= k {
                    break;
                }
            }
        }
        if resume_in.latest().is_some() && latched {
            // The brake is released by the next valid torque.
            latched = false;
            ctx.events
                .event(ctx.clock.time(), "resume", "resume message");
        }
        if let Some(r) = last_command {
            let age_cycles = (k + 1 - r) as f64;
            let age_at_period_end = age_cycles * h;
            let received = r as f64 * h;
            if !braked && age_cycles > timeout_cycles + 1e-9 {
                braked = true;
                latched = true;
                ctx.events.event(
                    t,
                    "brake",
                    &format!(
                        "last torque received at {received:.6} s would be {:.1} ms old; latched until resume",
                        1e3 * age_at_period_end
                    ),
                );
            }
        }
        if let Some(f) = &mut log {
            let row = plant
                .q
                .iter()
                .chain(plant.v.iter())
                .chain(tau.iter())
                .map(|x| format!("{x:.9e}"))
                .collect::<Vec<_>>()
                .join(",");
            let lag = command_tick.map_or(-1, |c| k as i64 - c as i64);
            writeln!(
                f,
                "{t:.6},{k},{row},{},{lag},{:.1},{put_us:.1}",
                braked as u8,
                late * 1e6
            )?;
        }
        if braked {
            plant.v.fill(0.0);
        } else if let Err(e) = plant.advance(&tau, h, setup.substeps) {
            ctx.events.event(t, "plant_failed", &e.to_string());
            anyhow::bail!("the plant failed at t = {t:.3} s: {e}");
        }
    }
    if let Some(f) = &mut log {
        f.flush()?;
    }
    let c = torque_in.inbox.counts;
    ctx.events.event(
        ctx.clock.time(),
        "counts",
        &format!(
            "torque accepted {} malformed {} wrong_version {} foreign {} duplicated {} out_of_order {} refused {refused}",
            c.accepted, c.malformed, c.wrong_version, c.foreign, c.duplicated, c.out_of_order
        ),
    );
    ctx.events.event(
        ctx.clock.time(),
        "cycles",
        &format!("late_over_one_period {late_cycles}"),
    );
    ctx.events.event(ctx.clock.time(), "end", "");
    Ok(())
}
