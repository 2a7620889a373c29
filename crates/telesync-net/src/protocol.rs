//! The messages between the nodes: one message type per key expression, each with a header that
//! carries the protocol version, the sender's sequence number, its time-stamp and the run's token.
//!
//! The byte layout is in [`crate::codec`] and in `docs/protocol.md`.

/// Version of the byte layout; a message of another version is counted and dropped.
pub const PROTOCOL_VERSION: u16 = 2;

/// The two bytes every message starts with ("TS").
pub const MAGIC: [u8; 2] = *b"TS";

/// Most joints a message carries.
pub const MAX_JOINTS: usize = 16;

/// Most obstacles a frame carries (the controller uses at most this many too).
pub const MAX_FRAME_OBSTACLES: usize = telesync_core::control::MAX_OBSTACLES;

/// Default key prefix; every key is `PREFIX/…`.
pub const DEFAULT_PREFIX: &str = "telesync";

/// What a message is; its number is the header's `kind` byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    /// Master joint readings, master → controller.
    MasterJoints = 1,
    /// Obstacle observations of one camera frame, camera → controller.
    Obstacles = 2,
    /// The slave's joint state (encoder readings), robot → controller and camera.
    JointState = 3,
    /// Joint torques, controller → robot.
    Torque = 4,
    /// The controller's status after a tick, controller → anyone logging.
    Status = 5,
    /// Release of the robot's latched brake, operator → robot.
    Resume = 6,
}

impl Topic {
    pub const ALL: [Topic; 6] = [
        Topic::MasterJoints,
        Topic::Obstacles,
        Topic::JointState,
        Topic::Torque,
        Topic::Status,
        Topic::Resume,
    ];

    /// The key expression under `prefix`.
    pub fn key(self, prefix: &str) -> String {
        format!("{prefix}/{}", self.suffix())
    }

    /// The part of the key after the prefix, also the name `--fault` specifications use.
    pub fn suffix(self) -> &'static str {
        match self {
            Topic::MasterJoints => "master/joints",
            Topic::Obstacles => "camera/obstacles",
            Topic::JointState => "robot/joint_state",
            Topic::Torque => "controller/torque",
            Topic::Status => "controller/status",
            Topic::Resume => "robot/resume",
        }
    }

    /// The topic of a `kind` byte.
    pub fn from_kind(kind: u8) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| *t as u8 == kind)
    }

    /// The topic named by its key suffix (`master/joints`) or its last word (`joints`).
    pub fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL
            .into_iter()
            .find(|t| t.suffix() == name || t.suffix().rsplit('/').next() == Some(name))
    }
}

/// What every message starts with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Header {
    /// The run's token: peers of another run, or without it, are dropped.
    pub token: u64,
    /// The sender's sequence number on this topic, from 1, increasing by one a message.
    pub seq: u64,
    /// The sender's clock at sending (UNIX time, ns).
    pub stamp_ns: i64,
    /// Time of the sample on the run's clock (s): the joint readings' tick, a frame's capture.
    pub time: f64,
}

/// A fixed-capacity list of f64 (joints or obstacle fields), so that decoding allocates nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Values<const N: usize> {
    len: usize,
    data: [f64; N],
}

impl<const N: usize> Values<N> {
    /// The first `min(values.len(), N)` entries of `values`.
    pub fn from_slice(values: &[f64]) -> Self {
        let len = values.len().min(N);
        let mut data = [0.0; N];
        data[..len].copy_from_slice(&values[..len]);
        Self { len, data }
    }

    pub fn as_slice(&self) -> &[f64] {
        &self.data[..self.len]
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// Joint values (n ≤ [`MAX_JOINTS`]).
pub type Joints = Values<MAX_JOINTS>;

/// One obstacle seen by the camera: centre (m, robot base frame) and radius (m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Obstacle {
    pub position: [f64; 3],
    pub radius: f64,
}

/// The controller's supervision mode, as it reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Following the master.
    Normal = 0,
    /// Master readings late: target held still.
    Held = 1,
    /// Protective stop: the tool held where it was, obstacle term on.
    Stopped = 2,
    /// Joining the master's target again, rate-limited.
    Joining = 3,
}

impl Mode {
    pub fn from_byte(b: u8) -> Option<Mode> {
        [Mode::Normal, Mode::Held, Mode::Stopped, Mode::Joining]
            .into_iter()
            .find(|m| *m as u8 == b)
    }

    pub fn name(self) -> &'static str {
        match self {
            Mode::Normal => "normal",
            Mode::Held => "held",
            Mode::Stopped => "stopped",
            Mode::Joining => "joining",
        }
    }
}

/// A message's body.
///
/// Fixed-size arrays, not vectors, so that receiving allocates nothing; an obstacle frame is the
/// largest (about 1 kB), and a message lives on the stack for one tick.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Body {
    /// Master joint positions (rad).
    MasterJoints { q: Joints },
    /// The obstacles of one frame (header time: capture time).
    Obstacles {
        count: usize,
        obstacles: [Obstacle; MAX_FRAME_OBSTACLES],
    },
    /// Slave joint positions (rad) and velocities (rad/s) at control tick `tick`.
    JointState { tick: u64, q: Joints, v: Joints },
    /// Joint torques (N·m) computed from the joint state of tick `tick`.
    Torque { tick: u64, tau: Joints },
    /// After the tick `tick`: mode, |e| (m), the smallest link clearance (m), I_a.
    Status {
        tick: u64,
        mode: Mode,
        error_norm: f64,
        min_clearance: f64,
        objective: f64,
    },
    /// Release the robot's brake.
    Resume,
}

impl Body {
    pub fn topic(&self) -> Topic {
        match self {
            Body::MasterJoints { .. } => Topic::MasterJoints,
            Body::Obstacles { .. } => Topic::Obstacles,
            Body::JointState { .. } => Topic::JointState,
            Body::Torque { .. } => Topic::Torque,
            Body::Status { .. } => Topic::Status,
            Body::Resume => Topic::Resume,
        }
    }

    /// An obstacle frame of `obstacles` (at most [`MAX_FRAME_OBSTACLES`] are kept).
    pub fn obstacles(obstacles: &[Obstacle]) -> Body {
        let count = obstacles.len().min(MAX_FRAME_OBSTACLES);
        let mut all = [Obstacle::default(); MAX_FRAME_OBSTACLES];
        all[..count].copy_from_slice(&obstacles[..count]);
        Body::Obstacles {
            count,
            obstacles: all,
        }
    }
}

/// A whole message.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    pub header: Header,
    pub body: Body,
}
