//! Faults `telesync-net teleop --fault` injects, for tests and demonstrations:
//! `kill:ROLE@T`, `pause:ROLE@T:DURATION` (SIGSTOP, then SIGCONT), `drop:TOPIC@T:DURATION`
//! (the sender publishes nothing on TOPIC for DURATION), `garbage:TOPIC@T:COUNT` (COUNT malformed
//! messages on TOPIC, COUNT well-formed ones without the run's token, then COUNT duplicates of its
//! last genuine message). Times are scenario seconds.

use std::fmt;
use std::str::FromStr;

use crate::protocol::Topic;

/// Most malformed messages one `garbage` fault sends.
pub const MAX_GARBAGE: usize = 10_000;

/// One of the four node roles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    Robot,
    Controller,
    Master,
    Camera,
}

impl Role {
    pub const ALL: [Role; 4] = [Role::Robot, Role::Controller, Role::Master, Role::Camera];

    pub fn name(self) -> &'static str {
        match self {
            Role::Robot => "robot",
            Role::Controller => "controller",
            Role::Master => "master",
            Role::Camera => "camera",
        }
    }

    /// The node that publishes `topic` (the resume message comes from the operator: none).
    pub fn publisher_of(topic: Topic) -> Option<Role> {
        match topic {
            Topic::MasterJoints => Some(Role::Master),
            Topic::Obstacles => Some(Role::Camera),
            Topic::JointState => Some(Role::Robot),
            Topic::Torque | Topic::Status => Some(Role::Controller),
            Topic::Resume => None,
        }
    }
}

impl FromStr for Role {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Role::ALL
            .into_iter()
            .find(|r| r.name() == s)
            .ok_or_else(|| format!("{s:?}: expected robot, controller, master or camera"))
    }
}

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    Kill(Role),
    Pause(Role, f64),
    Drop(Topic, f64),
    Garbage(Topic, usize),
}

/// A fault at scenario time `at` (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    pub at: f64,
    pub kind: FaultKind,
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self.kind {
            FaultKind::Kill(r) => write!(f, "kill:{}@{}", r.name(), self.at),
            FaultKind::Pause(r, d) => write!(f, "pause:{}@{}:{d}", r.name(), self.at),
            FaultKind::Drop(t, d) => write!(f, "drop:{}@{}:{d}", t.suffix(), self.at),
            FaultKind::Garbage(t, c) => write!(f, "garbage:{}@{}:{c}", t.suffix(), self.at),
        }
    }
}

fn number(s: &str, what: &str, spec: &str) -> Result<f64, String> {
    let x: f64 = s
        .parse()
        .map_err(|_| format!("{spec:?}: {what} {s:?} is not a number"))?;
    if !(0.0..=crate::nodes::MAX_DURATION_S).contains(&x) {
        return Err(format!(
            "{spec:?}: {what} must be between 0 and {} s",
            crate::nodes::MAX_DURATION_S
        ));
    }
    Ok(x)
}

fn topic(s: &str, spec: &str) -> Result<Topic, String> {
    Topic::from_name(s).ok_or_else(|| {
        format!("{spec:?}: unknown topic {s:?} (joints, obstacles, joint_state, torque, status, resume)")
    })
}

impl FromStr for Fault {
    type Err = String;
    fn from_str(spec: &str) -> Result<Self, String> {
        let usage = || {
            format!("{spec:?}: expected kill:ROLE@T, pause:ROLE@T:DURATION, drop:TOPIC@T:DURATION or garbage:TOPIC@T:COUNT")
        };
        let (kind, rest) = spec.split_once(':').ok_or_else(usage)?;
        let (target, when) = rest.split_once('@').ok_or_else(usage)?;
        let (at, arg) = match when.split_once(':') {
            Some((a, b)) => (a, Some(b)),
            None => (when, None),
        };
        let at = number(at, "time", spec)?;
        let kind = match (kind, arg) {
            ("kill", None) => FaultKind::Kill(target.parse()?),
            ("pause", Some(d)) => FaultKind::Pause(target.parse()?, number(d, "duration", spec)?),
            ("drop", Some(d)) => {
                FaultKind::Drop(topic(target, spec)?, number(d, "duration", spec)?)
            }
            ("garbage", Some(c)) => {
                let count: usize = c
                    .parse()
                    .map_err(|_| format!("{spec:?}: count {c:?} is not a whole number"))?;
                if count == 0 || count > MAX_GARBAGE {
                    return Err(format!("{spec:?}: count must be 1 to {MAX_GARBAGE}"));
                }
                FaultKind::Garbage(topic(target, spec)?, count)
            }
            _ => return Err(usage()),
        };
        Ok(Fault { at, kind })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_form_parses_and_prints_back() {
        for spec in [
            "kill:controller@8",
            "pause:master@10:0.3",
            "drop:obstacles@5:2",
            "garbage:torque@3:50",
        ] {
            let f: Fault = spec.parse().unwrap();
            let again: Fault = f.to_string().parse().unwrap();
            assert_eq!(f, again, "{spec}");
        }
        assert_eq!(
            "pause:master@10:0.3".parse::<Fault>().unwrap().kind,
            FaultKind::Pause(Role::Master, 0.3)
        );
    }

    #[test]
    fn bad_specs_name_what_is_wrong() {
        assert!("kill:pilot@3"
            .parse::<Fault>()
            .unwrap_err()
            .contains("robot, controller"));
        assert!("garbage:torque@3:0"
            .parse::<Fault>()
            .unwrap_err()
            .contains("1 to"));
        assert!("pause:master@-1:2".parse::<Fault>().is_err());
        assert!("drop:nothing@1:1"
            .parse::<Fault>()
            .unwrap_err()
            .contains("unknown topic"));
        assert!("kill:robot".parse::<Fault>().is_err());
    }
}
