//! The master reading and the obstacle frame a joint state is computed with.
//!
//! The master reading is the one sampled with the state (the master and the robot sample at the
//! same instants, h apart): the newest sampled by the state's time + h/2, waited for up to
//! [`MASTER_WAIT`]·h past the state's time when the one in use is older than that; a reading
//! sampled later is held back for its own tick. The obstacle frame is the newest captured at
//! least the camera's latency before that horizon; a later one is held back likewise.

use std::time::Instant;

use nalgebra::Vector3;
use telesync_core::control::ObstacleObservation;

use super::MASTER_WAIT;
use crate::clock::RunClock;
use crate::protocol::{Body, Message};
use crate::transport::Receiver;

/// The newest master reading and obstacle frame for the state being computed, and those
/// received ahead of it.
pub(super) struct Latest {
    /// Control period (s).
    h: f64,
    /// The camera's latency (s).
    camera_latency: f64,
    /// The master reading in use: (joints, sample time s).
    pub master_q: Option<([f64; 3], f64)>,
    /// One received ahead of the state being computed.
    master_ahead: Option<([f64; 3], f64)>,
    /// The obstacle frame in use, and its capture time (s).
    pub obstacles: Vec<ObstacleObservation>,
    pub obstacles_time: Option<f64>,
    frame_ahead: Option<Message>,
}

impl Latest {
    pub fn new(h: f64, camera_latency: f64) -> Self {
        Self {
            h,
            camera_latency,
            master_q: None,
            master_ahead: None,
            obstacles: Vec::with_capacity(32),
            obstacles_time: None,
            frame_ahead: None,
        }
    }

    /// Takes in what has come for a joint state sampled at `time` (s).
    pub fn receive(
        &mut self,
        time: f64,
        spin_until: Instant,
        clock: &RunClock,
        master_in: &mut Receiver,
        obstacle_in: &mut Receiver,
    ) {
        let horizon = time + 0.5 * self.h;
        self.receive_master(time, horizon, clock, spin_until, master_in);
        self.receive_obstacles(horizon, obstacle_in);
    }

    /// The master reading sampled with this state: waited for briefly if it is on its way,
    /// never one sampled after `horizon`.
    fn receive_master(
        &mut self,
        time: f64,
        horizon: f64,
        clock: &RunClock,
        spin_until: Instant,
        master_in: &mut Receiver,
    ) {
        if let Some(a) = self.master_ahead.take() {
            if a.1 <= horizon {
                self.master_q = Some(a);
            } else {
                self.master_ahead = Some(a);
            }
        }
        if self.master_ahead.is_some() {
            return;
        }
        let master_deadline = clock.wait_deadline(time, MASTER_WAIT * self.h);
        loop {
            let next = match self.master_q {
                Some((_, mt)) if mt + 0.5 * self.h >= time => master_in.try_next(),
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
                self.master_ahead = Some((a, msg.header.time));
                break;
            }
            self.master_q = Some((a, msg.header.time));
        }
    }

    /// The newest obstacle frame delivered by now, captured at least the camera's latency
    /// before `horizon`.
    fn receive_obstacles(&mut self, horizon: f64, obstacle_in: &mut Receiver) {
        loop {
            let msg = match self.frame_ahead.take() {
                Some(m) => m,
                None => match obstacle_in.try_next() {
                    Some(m) => m,
                    None => break,
                },
            };
            if msg.header.time + self.camera_latency > horizon {
                self.frame_ahead = Some(msg);
                break;
            }
            if let Body::Obstacles {
                count,
                obstacles: o,
            } = msg.body
            {
                self.obstacles.clear();
                self.obstacles
                    .extend(o[..count].iter().map(|o| ObstacleObservation {
                        position: Vector3::from(o.position),
                        radius: o.radius,
                        stamp: msg.header.time,
                    }));
                self.obstacles_time = Some(msg.header.time);
            }
        }
    }
}
