//! What keeps the slave safe besides the paper's law, as parameters: the box on τ_O, the
//! joint-limit guard's and the divergence monitor's settings.

use super::guard::{brake_torques, LimitGuardParams};
use super::monitor::MonitorParams;
use super::params::{ControllerParams, ParamError};
use crate::RobotModel;

/// What keeps the slave safe besides the paper's law: the box on τ_O, the joint-limit guard and
/// the divergence monitor (n = number of joints). [`SafetyParams::for_model`] gives defaults
/// from the robot's effort limits and inertia; [`super::Controller::new`] uses them.
#[derive(Debug, Clone, PartialEq)]
pub struct SafetyParams {
    /// Bound τ_O,max of the box |τ_O,i| ≤ τ_O,max,i onto which the gradient flow is projected
    /// (n, N·m or N).
    pub tau_o_limit: Vec<f64>,
    /// The joint-limit guard.
    pub limit_guard: LimitGuardParams,
    /// The divergence monitor of the optimal term.
    pub monitor: MonitorParams,
}

/// Share of each joint's brake torque (its effort limit, where it has one) that τ_O may use.
///
/// A quarter leaves three quarters of the effort to the PID that tracks the master, and is
/// still far above what the optimal term needs on the paper's task (|τ_O| < 0.2 N·m against
/// 10 N·m of effort).
pub const TAU_O_SHARE_OF_EFFORT: f64 = 0.25;

impl SafetyParams {
    /// Defaults for `model` under `params`: τ_O,max = [`TAU_O_SHARE_OF_EFFORT`] × the
    /// [`brake_torques`] (the effort limit where the model has one), the guard of
    /// [`LimitGuardParams::for_model`] and the monitor's default thresholds.
    pub fn for_model(model: &RobotModel, params: &ControllerParams) -> Self {
        Self {
            tau_o_limit: brake_torques(model)
                .iter()
                .map(|b| TAU_O_SHARE_OF_EFFORT * b)
                .collect(),
            limit_guard: LimitGuardParams::for_model(model, params),
            monitor: MonitorParams::default(),
        }
    }

    /// Checks sizes and ranges against `model` and `params`; errors name the parameter.
    pub fn validate(
        &self,
        model: &RobotModel,
        params: &ControllerParams,
    ) -> Result<(), ParamError> {
        let n = model.dof();
        let err = |name, message: String| Err(ParamError { name, message });
        if self.tau_o_limit.len() != n {
            return err(
                "tau_o_limit",
                format!(
                    "|tau_o_limit| = {}, the robot needs {n}",
                    self.tau_o_limit.len()
                ),
            );
        }
        for (i, (&limit, effort)) in self
            .tau_o_limit
            .iter()
            .zip(model.effort_limits())
            .enumerate()
        {
            if !(limit.is_finite() && limit >= 0.0 && limit <= effort) {
                return err(
                    "tau_o_limit",
                    format!("tau_o_limit[{i}] = {limit}: expected 0 ≤ τ_O,max ≤ the effort limit {effort}"),
                );
            }
        }
        self.limit_guard
            .validate(model, params)
            .or_else(|message| err("limit_guard", message))?;
        self.monitor
            .validate()
            .or_else(|message| err("monitor", message))
    }
}
