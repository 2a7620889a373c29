//! Everything a run needs, built from a checked scenario.

use telesync_core::control::{ControllerParams, SafetyParams};
use telesync_core::{PantographMaster, RobotModel};

use telesync_vision::{CameraConfig, ConfigError};

use super::schema::{CameraSection, EncoderSection, Method};
use crate::obstacle_path::ScriptedObstacle;
use crate::operator::Operator;
use crate::sensors::ObstacleCamera;

/// Everything a run needs, built from a scenario by [`super::Scenario::build`].
#[derive(Debug, Clone)]
pub struct ExperimentSetup {
    pub name: String,
    /// The slave controller of the main run (see [`crate::methods`]).
    pub method: Method,
    /// Length of the run (s).
    pub duration: f64,
    /// Errors before this time are left out of the error statistics (s).
    pub transient: f64,
    pub compare_pid_only: bool,
    pub slave: RobotModel,
    /// The simulated slave where it differs from the controller's model `slave`: the scenario's
    /// model errors (`[plant]` `mass_scale`, `com_scale`, `friction_scale`,
    /// `rotor_inertia_scale`); `None` simulates `slave` itself.
    pub plant_model: Option<RobotModel>,
    /// Slave joint positions at t = 0 (n, rad), strictly inside the joint limits.
    pub slave_q0: Vec<f64>,
    pub master: PantographMaster,
    pub operator: Operator,
    pub params: ControllerParams,
    /// The controller's safety layer (the τ_O box, the joint-limit guard, the monitor) where the
    /// scenario sets it; `None` takes the defaults for `slave` ([`SafetyParams::for_model`]).
    pub safety: Option<SafetyParams>,
    pub obstacles: Vec<ScriptedObstacle>,
    /// Plant integration steps per control period.
    pub substeps: usize,
    /// Control-period jitter (s): tick k runs at k·period + U(0, jitter), seeded by the
    /// encoders' seed; 0 for ticks on time.
    pub period_jitter: f64,
    pub encoders: EncoderSection,
    pub camera: CameraSection,
}

impl ExperimentSetup {
    /// Control ticks in the run: duration / period, rounded (at least 1 for a built scenario).
    pub fn ticks(&self) -> usize {
        super::bounds::ticks(self.duration, self.params.period) as usize
    }

    /// The safety layer the controller runs with: [`Self::safety`], or the defaults for the
    /// slave and the parameters.
    pub fn safety_params(&self) -> SafetyParams {
        self.safety
            .clone()
            .unwrap_or_else(|| SafetyParams::for_model(&self.slave, &self.params))
    }

    /// The model the plant simulates: [`Self::plant_model`], or the controller's.
    pub fn simulated_slave(&self) -> &RobotModel {
        self.plant_model.as_ref().unwrap_or(&self.slave)
    }

    /// The master's joints at t = 0.
    pub fn master_start(&self) -> [f64; 3] {
        self.operator
            .joints(0.0)
            .unwrap_or([0.0, std::f64::consts::FRAC_PI_2, 0.0])
    }

    /// The obstacle camera the scenario asks for (its `mode`: the vision pipeline or the true
    /// centres), its settings checked (a built scenario's always pass).
    pub fn obstacle_camera(&self) -> Result<Box<dyn ObstacleCamera>, ConfigError> {
        Ok(self.camera.config().build()?)
    }

    /// The camera's settings as the vision crate types them.
    pub fn camera_config(&self) -> CameraConfig {
        self.camera.config()
    }
}
