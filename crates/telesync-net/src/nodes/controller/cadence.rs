//! Which tick the controller runs and the joint state it computes with.
//!
//! Tick k wakes at k·h, takes the newest new joint state already in (if fresh: at most one
//! period old by the robot's time-stamp; else counted stale), or else waits for one until
//! [`STATE_WAIT`]·h past the tick, spinning for the first [`STATE_SPIN`]·h. No state is a late
//! tick. A robot ahead is followed from its tick on; a state of an earlier tick is used, and the
//! same tick then waits on, within the same deadline, for its own state. Ticks of the robot
//! that never reached the controller are counted late.

use std::time::Instant;

use crate::clock::unix_ns;
use crate::clock::RunClock;
use crate::events::EventLog;
use crate::protocol::{Body, Header, Joints, Message};
use crate::transport::Receiver;

use super::{STATE_SPIN, STATE_WAIT};

/// A tick's waits: how late the loop woke (s), the deadline of the wait for the state and the
/// end of its spin.
#[derive(Debug, Clone, Copy)]
struct Waits {
    wake_late: f64,
    deadline: Instant,
    spin_until: Instant,
}

/// The joint state a tick computes with.
pub(super) struct TakenState {
    pub header: Header,
    /// The robot's tick of the state.
    pub tick: u64,
    pub q: Joints,
    pub v: Joints,
    /// UNIX times (ns) when Zenoh's callback received it and when the loop took it.
    pub received_ns: i64,
    pub taken_ns: i64,
    /// How late the loop woke for its tick (s).
    pub wake_late: f64,
    /// The end of the tick's spin, for the master reading's wait too.
    pub spin_until: Instant,
}

/// The loop's place among the ticks, and its counts of late ticks and stale states.
pub(super) struct Cadence {
    /// Control period (s).
    h: f64,
    /// The next tick to run.
    pub next_k: u64,
    last_state_tick: Option<u64>,
    /// This tick's wake-up lateness and waits, kept when it goes on waiting for its own state.
    again: Option<Waits>,
    pub late_ticks: u64,
    pub stale_states: u64,
}

impl Cadence {
    pub fn new(h: f64) -> Self {
        Self {
            h,
            next_k: 0,
            last_state_tick: None,
            again: None,
            late_ticks: 0,
            stale_states: 0,
        }
    }

    /// Runs the next tick up to its joint state: the state to compute with, or `None` (a late
    /// tick, or the wait on for a tick's own state ended without it).
    pub fn next_state(
        &mut self,
        clock: &RunClock,
        events: &mut EventLog,
        state_in: &mut Receiver,
    ) -> Option<TakenState> {
        let h = self.h;
        let k = self.next_k;
        self.next_k = k + 1;
        let t = k as f64 * h;
        // The next joint state (of this tick, or of an earlier one from a robot running late:
        // it is used if it is fresh); late, the wait starts now.
        let waiting_on = self.again.is_some();
        let waits = match self.again.take() {
            Some(waits) => waits,
            None => Waits {
                wake_late: clock.sleep_until(t),
                deadline: clock.wait_deadline(t, STATE_WAIT * h),
                spin_until: clock.wait_deadline(t, STATE_SPIN * h),
            },
        };
        let state = self.receive(t, waits, events, state_in);
        let taken_ns = unix_ns();
        let Some(state) = state else {
            if !waiting_on {
                self.count_late(t, events);
            }
            // Else this tick computed already; its own state, if it comes, is used next tick
            // (or counted late there).
            return None;
        };
        let Body::JointState { tick, q, v } = state.body else {
            return None;
        };
        self.follow(k, tick, waits);
        Some(TakenState {
            header: state.header,
            tick,
            q,
            v,
            received_ns: state_in.received_ns,
            taken_ns,
            wake_late: waits.wake_late,
            spin_until: waits.spin_until,
        })
    }

    /// The newest new state already in, if fresh; else the next fresh one to come in the wait.
    fn receive(
        &mut self,
        t: f64,
        waits: Waits,
        events: &mut EventLog,
        state_in: &mut Receiver,
    ) -> Option<Message> {
        let h = self.h;
        let last_state_tick = self.last_state_tick;
        let is_new = |m: &Message| match m.body {
            Body::JointState { tick, .. } => last_state_tick.is_none_or(|last| tick > last),
            _ => false,
        };
        let age_ns = |m: &Message| unix_ns() - m.header.stamp_ns;
        let fresh = |m: &Message| age_ns(m) as f64 <= h * 1e9;
        let mut state = None;
        while let Some(msg) = state_in.try_next() {
            if is_new(&msg) {
                state = Some(msg);
            }
        }
        if let Some(old) = state.take_if(|m| !fresh(m)) {
            self.stale_states += 1;
            let stale_states = self.stale_states;
            if stale_states == 1 || stale_states.is_power_of_two() {
                events.event(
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
            while let Some(msg) = state_in.next_before_spinning(waits.deadline, waits.spin_until) {
                if is_new(&msg) && fresh(&msg) {
                    state = Some(msg);
                    break;
                }
            }
        }
        state
    }

    fn count_late(&mut self, t: f64, events: &mut EventLog) {
        self.late_ticks += 1;
        let late_ticks = self.late_ticks;
        if late_ticks == 1 || late_ticks.is_power_of_two() {
            events.event(
                t,
                "late_tick",
                &format!("no fresh joint state; {late_ticks} late ticks so far"),
            );
        }
    }

    /// Tick `k` took the state of the robot's tick `tick` (with the tick's `waits`).
    fn follow(&mut self, k: u64, tick: u64, waits: Waits) {
        // A robot ahead of this loop (after a stall) is followed from its tick on. A state of an
        // earlier tick (one that came after its tick's wait) is used, and then this tick waits
        // on for its own state within the same deadline: else each tick would take the state
        // of the one before, a period old, from then on.
        self.next_k = self.next_k.max(tick + 1);
        if tick < k {
            self.next_k = k;
            self.again = Some(waits);
        }
        if self.last_state_tick.is_some_and(|last| tick > last + 1) {
            self.late_ticks += tick - self.last_state_tick.unwrap_or(0) - 1;
        }
        self.last_state_tick = Some(tick);
    }
}
