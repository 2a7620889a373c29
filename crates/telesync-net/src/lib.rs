//! telesync on-line: the paper's system as four processes talking over Zenoh, in real time.
//!
//! - [`protocol`] and [`codec`]: the messages and their versioned little-endian layout;
//!   [`inbox`]: what a receiver drops (malformed, wrong version, foreign, duplicated, out of order).
//! - [`nodes`]: master, camera, robot and controller, each a process with its event log.
//! - [`supervisor`]: the controller's watchdogs on the master and the camera (hold, protective
//!   stop, rate-limited rejoin); the robot's brake on stale torques is in [`nodes::robot`].
//! - [`teleop`]: starts the four on loopback, injects faults, and writes the run's results.
//! - [`params`]: the watchdog thresholds, from the scenario's `[online]` table.
//! - [`transport`]: Zenoh sessions, publishers and subscribers ([`arrivals`]: the hand-off
//!   from Zenoh's receiving thread to a node's loop); [`tls`]: TLS with mutual
//!   authentication, who may talk to the nodes.

pub mod arrivals;
pub mod clock;
pub mod codec;
pub mod events;
pub mod faults;
pub mod figures;
pub mod inbox;
pub mod nodes;
pub mod params;
pub mod protocol;
pub mod report;
pub mod supervisor;
pub mod teleop;
pub mod tls;
pub mod transport;
