//! The PID-only baseline: the paper's controller with τ_O ≡ 0.
//!
//! τ = Jᵀ(K_P e + K_D ė + K_I q_I) (+ G): the Cartesian PID alone, with no avoidance at all. It is
//! the paper's own comparison (the dashed arm of its Figure 6) and the nominal torque every other
//! method modifies. It runs through [`Controller`] with the optimal term off, so it gets the
//! controller's checks, effort cut and report unchanged.

use super::{
    ControlInput, Controller, ControllerParams, ParamError, SafetyParams, SlaveController,
    StepError, StepReport,
};
use crate::RobotModel;

/// The Cartesian PID alone (τ_O ≡ 0).
pub struct PidOnly {
    controller: Controller,
}

impl PidOnly {
    /// The PID of `params` for `slave`; `params.optimal_term` is set to false.
    pub fn new(slave: RobotModel, mut params: ControllerParams) -> Result<Self, ParamError> {
        params.optimal_term = false;
        Ok(Self {
            controller: Controller::new(slave, params)?,
        })
    }

    /// [`PidOnly::new`] with the given safety layer (the joint-limit guard acts on the PID too).
    pub fn with_safety(
        slave: RobotModel,
        mut params: ControllerParams,
        safety: SafetyParams,
    ) -> Result<Self, ParamError> {
        params.optimal_term = false;
        Ok(Self {
            controller: Controller::with_safety(slave, params, safety)?,
        })
    }
}

impl SlaveController for PidOnly {
    fn name(&self) -> &'static str {
        "pid_only"
    }

    fn model(&self) -> &RobotModel {
        self.controller.model()
    }

    fn params(&self) -> &ControllerParams {
        self.controller.params()
    }

    fn step(&mut self, input: &ControlInput) -> Result<&StepReport, StepError> {
        self.controller.step(input)
    }

    fn reset(&mut self) {
        self.controller.reset()
    }
}
