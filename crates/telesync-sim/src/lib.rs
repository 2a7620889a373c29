//! telesync's simulator: everything around the controller in the paper's experiment.
//!
//! - [`Plant`]: the "real" slave, its own state integrated by RK4 with the torque held.
//! - [`sensors`]: joint encoders at the control rate and the obstacle camera at 10 Hz.
//! - [`operator`]: a simulated operator writing a text in Hershey's script font with the master.
//! - [`obstacle_path`]: disks moving along timed, eased waypoints.
//! - [`scenario`]: every parameter of a run, from TOML; the paper's experiment is embedded.
//! - [`experiment`]: runs a scenario tick by tick and summarizes it; [`log_columns`] names and
//!   orders what each tick logs.

pub mod experiment;
pub mod font;
pub mod log_columns;
pub mod methods;
pub mod obstacle_path;
pub mod operator;
pub mod plant;
pub mod robots;
pub mod scenario;
pub mod sensors;
pub mod stats;
pub mod summary;
pub mod sweep;

pub use experiment::{Experiment, TickRecord};
pub use log_columns::LogColumns;
pub use plant::Plant;
pub use scenario::{Scenario, ScenarioError};
pub use summary::RunSummary;
