//! The controller's supervision of its inputs: which target the slave is given when the master
//! or the camera falls silent.
//!
//! With a master age a_M and an obstacle age a_O (s between the joint state's sample time and the
//! last accepted reading's, or the frame's capture; since the start when none has come):
//! - a_M ≤ hold and a_O ≤ stop: the master's target (`normal`);
//! - hold < a_M ≤ stop: the last target, held still (`held`);
//! - a_M > stop, or a_O > obstacle stop, or no master reading yet: protective stop, the tool held
//!   where it was when the stop began, the obstacle term still on (`stopped`);
//! - fresh again after a hold or a stop: the target moves with the master's velocity and closes
//!   the gap at `rejoin_speed` (m/s) until it reaches the master's target, so it never jumps by
//!   more than `rejoin_speed · dt` (`joining`). The first master reading is taken as it is, as
//!   the off-line experiment starts.

use telesync_core::control::TaskTarget;

use crate::params::OnlineParams;
use crate::protocol::Mode;

/// A change of mode, with its cause.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    pub from: Mode,
    pub to: Mode,
    pub cause: String,
}

/// What the supervisor reads each tick.
#[derive(Debug, Clone, Copy)]
pub struct Inputs {
    /// Tick interval (s).
    pub dt: f64,
    /// Age of the last master reading (s).
    pub master_age: f64,
    /// Whether any master reading has come.
    pub master_seen: bool,
    /// Age of the last obstacle frame (s).
    pub obstacle_age: f64,
    /// The master's target now (from the last reading).
    pub master_target: TaskTarget,
    /// The slave's tool position now, on the task axes (m).
    pub tool: [f64; 3],
}

/// The supervision state.
#[derive(Debug, Clone)]
pub struct Supervisor {
    params: OnlineParams,
    m: usize,
    mode: Mode,
    target: TaskTarget,
    obstacles_stale: bool,
    started: bool,
    followed: bool,
}

impl Supervisor {
    /// For `m` task axes; starts stopped until the first master reading.
    pub fn new(params: OnlineParams, m: usize) -> Self {
        Self {
            params,
            m,
            mode: Mode::Stopped,
            target: TaskTarget::default(),
            obstacles_stale: false,
            started: false,
            followed: false,
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The target for this tick, and the transitions it caused (at most two: obstacle
    /// staleness and the mode).
    pub fn update(&mut self, x: &Inputs, events: &mut Vec<Transition>) -> TaskTarget {
        if !self.started {
            // The first tick: hold the tool where it starts.
            self.started = true;
            self.target = TaskTarget::still(x.tool);
        }
        let p = &self.params;
        let stale = x.obstacle_age > p.obstacle_stale_s;
        if stale != self.obstacles_stale {
            self.obstacles_stale = stale;
            events.push(Transition {
                from: self.mode,
                to: self.mode,
                cause: if stale {
                    format!("obstacles {:.3} s old: last position kept", x.obstacle_age)
                } else {
                    "obstacles fresh again".to_string()
                },
            });
        }
        let stop_cause = if !x.master_seen {
            Some("no master reading yet".to_string())
        } else if x.master_age > p.master_stop_s {
            Some(format!("master readings {:.3} s old", x.master_age))
        } else if x.obstacle_age > p.obstacle_stop_s {
            Some(format!("obstacles {:.3} s old", x.obstacle_age))
        } else {
            None
        };
        match (self.mode, stop_cause) {
            (_, Some(cause)) => {
                if self.mode != Mode::Stopped {
                    self.target = TaskTarget::still(x.tool);
                    self.transition(Mode::Stopped, cause, events);
                }
                self.target
            }
            (_, None) if x.master_age > p.master_hold_s => {
                if self.mode == Mode::Normal || self.mode == Mode::Joining {
                    self.target = TaskTarget::still(self.target.position);
                    self.transition(
                        Mode::Held,
                        format!("master readings {:.3} s old", x.master_age),
                        events,
                    );
                }
                self.target
            }
            (Mode::Normal, None) => {
                self.target = x.master_target;
                self.target
            }
            (_, None) if !self.followed => {
                self.followed = true;
                self.target = x.master_target;
                self.transition(Mode::Normal, "first master reading".to_string(), events);
                self.target
            }
            (_, None) => self.join(x, events),
        }
    }

    /// One step with the master's motion, closing the gap by at most `rejoin_speed · dt`.
    fn join(&mut self, x: &Inputs, events: &mut Vec<Transition>) -> TaskTarget {
        if self.mode != Mode::Joining {
            self.transition(Mode::Joining, "fresh inputs".to_string(), events);
        }
        let m = self.m;
        let mut predicted = [0.0; 3];
        let mut gap = [0.0; 3];
        for k in 0..m {
            predicted[k] = self.target.position[k] + x.master_target.velocity[k] * x.dt;
            gap[k] = x.master_target.position[k] - predicted[k];
        }
        let distance = gap[..m].iter().map(|g| g * g).sum::<f64>().sqrt();
        let reach = self.params.rejoin_speed_m_s * x.dt;
        if distance <= reach {
            self.target = x.master_target;
            self.transition(
                Mode::Normal,
                "joined the master's target".to_string(),
                events,
            );
            return self.target;
        }
        let scale = reach / distance;
        for k in 0..m {
            self.target.position[k] = predicted[k] + scale * gap[k];
            self.target.velocity[k] = x.master_target.velocity[k] + scale * gap[k] / x.dt;
        }
        self.target
    }

    fn transition(&mut self, to: Mode, cause: String, events: &mut Vec<Transition>) {
        events.push(Transition {
            from: self.mode,
            to,
            cause,
        });
        self.mode = to;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(master_age: f64, obstacle_age: f64, master_x: f64) -> Inputs {
        Inputs {
            dt: 0.002,
            master_age,
            master_seen: true,
            obstacle_age,
            master_target: TaskTarget::still([master_x, 0.0, 0.0]),
            tool: [0.1, 0.0, 0.0],
        }
    }

    fn run(s: &mut Supervisor, x: &Inputs) -> (TaskTarget, Vec<Transition>) {
        let mut events = Vec::new();
        let t = s.update(x, &mut events);
        (t, events)
    }

    #[test]
    fn a_late_master_holds_then_stops_then_rejoins_without_a_jump() {
        let mut s = Supervisor::new(OnlineParams::default(), 2);
        // The first reading is taken as it is.
        let (t, _) = run(&mut s, &inputs(0.0, 0.0, 0.2));
        assert_eq!(s.mode(), Mode::Normal);
        assert_eq!(t.position[0], 0.2);
        // 30 ms without a reading: held at the last target, still.
        let (t, e) = run(&mut s, &inputs(0.03, 0.0, 0.25));
        assert_eq!((s.mode(), e.len()), (Mode::Held, 1));
        assert_eq!((t.position[0], t.velocity[0]), (0.2, 0.0));
        // 150 ms: protective stop at the tool.
        let (t, _) = run(&mut s, &inputs(0.15, 0.0, 0.25));
        assert_eq!(s.mode(), Mode::Stopped);
        assert_eq!(t.position[0], 0.1);
        // Fresh again, the master 0.15 m away: joined at the rejoin speed, never a jump.
        let mut previous = t.position[0];
        let mut ticks = 0;
        while s.mode() != Mode::Normal {
            let (t, _) = run(&mut s, &inputs(0.0, 0.0, 0.25));
            assert!((t.position[0] - previous).abs() <= 0.05 * 0.002 + 1e-12);
            previous = t.position[0];
            ticks += 1;
            assert!(ticks < 10_000, "never joined");
        }
        assert_eq!(previous, 0.25);
        // 0.15 m at 0.05 m/s: 3 s of 2 ms ticks.
        assert!((ticks as f64 - 1500.0).abs() <= 1.0, "{ticks} ticks");
    }

    #[test]
    fn a_silent_camera_is_logged_then_stops_the_slave() {
        let mut s = Supervisor::new(OnlineParams::default(), 2);
        run(&mut s, &inputs(0.0, 0.0, 0.2));
        let (_, e) = run(&mut s, &inputs(0.0, 0.6, 0.2));
        assert_eq!((s.mode(), e.len()), (Mode::Normal, 1));
        let (t, e) = run(&mut s, &inputs(0.0, 1.6, 0.2));
        assert_eq!((s.mode(), e.len()), (Mode::Stopped, 1));
        assert_eq!(t.position[0], 0.1);
    }

    #[test]
    fn without_a_master_reading_the_tool_is_held() {
        let mut s = Supervisor::new(OnlineParams::default(), 2);
        let mut x = inputs(0.0, 0.0, 0.2);
        x.master_seen = false;
        let (t, _) = run(&mut s, &x);
        assert_eq!((s.mode(), t.position[0]), (Mode::Stopped, 0.1));
    }
}
