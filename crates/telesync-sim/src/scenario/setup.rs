//! Everything a run needs, built from a checked scenario.

use telesync_core::control::ControllerParams;
use telesync_core::{PantographMaster, RobotModel};

use super::schema::{CameraSection, EncoderSection, Method};
use crate::obstacle_path::ScriptedObstacle;
use crate::operator::Operator;
use crate::sensors::{ObstacleCamera, TruePositionCamera};

/// Builds the vision pipeline's camera from the camera section (the vision crate's
/// `VisionCamera::from_scenario`, which the simulator cannot name: the vision crate depends on it).
pub type VisionCameraFactory = fn(&CameraSection) -> Box<dyn ObstacleCamera>;

/// Everything a run needs, built from a scenario by [`super::Scenario::build`].
#[derive(Debug, Clone)]
pub struct ExperimentSetup {
    pub name: String,
    /// The slave controller (only [`Method::Paper`] builds today).
    pub method: Method,
    /// Length of the run (s).
    pub duration: f64,
    /// Errors before this time are left out of the error statistics (s).
    pub transient: f64,
    pub compare_pid_only: bool,
    pub slave: RobotModel,
    /// Slave joint positions at t = 0 (n, rad), strictly inside the joint limits.
    pub slave_q0: Vec<f64>,
    pub master: PantographMaster,
    pub operator: Operator,
    pub params: ControllerParams,
    pub obstacles: Vec<ScriptedObstacle>,
    /// Plant integration steps per control period.
    pub substeps: usize,
    pub encoders: EncoderSection,
    pub camera: CameraSection,
}

impl ExperimentSetup {
    /// Control ticks in the run: duration / period, rounded (at least 1 for a built scenario).
    pub fn ticks(&self) -> usize {
        super::bounds::ticks(self.duration, self.params.period) as usize
    }

    /// The master's joints at t = 0.
    pub fn master_start(&self) -> [f64; 3] {
        self.operator
            .joints(0.0)
            .unwrap_or([0.0, std::f64::consts::FRAC_PI_2, 0.0])
    }

    /// The obstacle camera the scenario asks for: its `mode` is "vision" (built by `vision`) or
    /// "true_position" (the true centres with the section's noise).
    pub fn obstacle_camera(&self, vision: VisionCameraFactory) -> Box<dyn ObstacleCamera> {
        match self.camera.mode.as_str() {
            "vision" => vision(&self.camera),
            _ => Box::new(TruePositionCamera::new(
                self.camera.noise_m,
                self.camera.seed,
            )),
        }
    }
}
