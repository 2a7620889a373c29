//! The avoidance methods telesync compares, and the factory that builds each one's controller.
//!
//! - `paper`: the paper's controller, τ = Jᵀ F_PID + τ_O by the gradient flow, its eq (19)
//!   link-end distance (Portillo-Vélez et al.);
//! - `closest_point`: the same, with the closest point of each link;
//! - `pid_only`: τ_O ≡ 0, the Cartesian PID alone (the paper's comparison);
//! - `potential_field`: Khatib's FIRAS potential field (1986) at each link's closest point and
//!   on the joint limits, added to the same PID, not projected (the null-space variant exists as
//!   [`PotentialFieldParams::null_space`]; unprojected, it can also move the tool link);
//! - `cbf`: the exponential control-barrier-function QP filter around the same PID (Ames et al.
//!   2019; Nguyen and Sreenath 2016), in `telesync-cbf`, built with the `cbf` feature.
//!
//! Every method gets the scenario's gains, task, period and gravity compensation and the same
//! safety layer (the scenario's [`SafetyParams`]: the box of the avoidance torque, the effort
//! limits, the joint-limit guard), and runs through the one [`SlaveController`] step.

use std::fmt;

use serde::{Deserialize, Serialize};
use telesync_core::control::{
    Controller, ControllerParams, ObstacleDistance, ParamError, PidOnly, PotentialField,
    PotentialFieldParams, SafetyParams, SlaveController,
};
use telesync_core::RobotModel;

/// One avoidance method.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    #[default]
    Paper,
    ClosestPoint,
    PidOnly,
    PotentialField,
    Cbf,
}

impl Method {
    /// Every method, in the order of the tables.
    pub const ALL: [Method; 5] = [
        Method::Paper,
        Method::ClosestPoint,
        Method::PidOnly,
        Method::PotentialField,
        Method::Cbf,
    ];

    /// The key of the method in scenarios, on the command line and in results.
    pub fn key(self) -> &'static str {
        match self {
            Method::Paper => "paper",
            Method::ClosestPoint => "closest_point",
            Method::PidOnly => "pid_only",
            Method::PotentialField => "potential_field",
            Method::Cbf => "cbf",
        }
    }

    /// The method of a key.
    pub fn from_key(key: &str) -> Result<Self, String> {
        Self::ALL
            .into_iter()
            .find(|m| m.key() == key)
            .ok_or_else(|| {
                format!(
                    "unknown method {key:?}: expected one of {}",
                    Self::ALL.map(|m| m.key()).join(", ")
                )
            })
    }

    /// Whether the method runs the paper's on-line optimal term τ_O (`paper`, `closest_point`);
    /// the others avoid by other means (`potential_field`, `cbf`) or not at all (`pid_only`).
    pub fn has_optimal_term(self) -> bool {
        matches!(self, Method::Paper | Method::ClosestPoint)
    }

    /// Whether this build can run the method (`cbf` needs the `cbf` feature).
    pub fn available(self) -> bool {
        self != Method::Cbf || cfg!(feature = "cbf")
    }

    /// The methods this build can run.
    pub fn available_all() -> Vec<Method> {
        Self::ALL.into_iter().filter(|m| m.available()).collect()
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(self.key())
    }
}

/// What the torque a controller named `controller` adds to the shared PID is (the quantity of
/// [`RunSummary::max_abs_tau_o_nm`](crate::RunSummary::max_abs_tau_o_nm) and of the logs'
/// τ_O columns), for reports: the paper's controllers add τ_O (none with `optimal_term` off),
/// the potential field its repulsive torque (projected in its null-space variant), the CBF
/// filter its correction of the PID's torque cut to the effort limits.
pub fn added_torque(controller: &str, optimal_term: bool) -> &'static str {
    match controller {
        "paper" | "closest_point" if optimal_term => "optimal term τ_O",
        "paper" | "closest_point" | "pid_only" => "none (τ_O = 0)",
        "potential_field" => "repulsive torque τ_rep",
        "potential_field_null_space" => "repulsive torque N τ_rep (null-space projected)",
        "cbf" => "filter correction τ_CBF − sat(τ_task)",
        _ => "added torque",
    }
}

/// A method that could not be built.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum MethodError {
    #[error("the method's parameters do not fit the robot: {0}")]
    Params(#[from] ParamError),
    #[error("method {0} is not in this build: rebuild with `--features cbf`")]
    NotBuilt(Method),
}

/// The controller of `method` for `slave` with the scenario's `params` (its gains, task and
/// limits; `optimal_term` and `obstacle_distance` are set by the method).
pub fn build(
    method: Method,
    slave: RobotModel,
    params: &ControllerParams,
    safety: &SafetyParams,
) -> Result<Box<dyn SlaveController>, MethodError> {
    let mut params = params.clone();
    params.optimal_term = true;
    Ok(match method {
        Method::Paper => {
            params.obstacle_distance = ObstacleDistance::LinkEnd;
            Box::new(Controller::with_safety(slave, params, safety.clone())?)
        }
        Method::ClosestPoint => {
            params.obstacle_distance = ObstacleDistance::ClosestPoint;
            Box::new(Controller::with_safety(slave, params, safety.clone())?)
        }
        Method::PidOnly => Box::new(PidOnly::with_safety(slave, params, safety.clone())?),
        Method::PotentialField => Box::new(PotentialField::with_safety(
            slave,
            params,
            PotentialFieldParams::default(),
            safety.clone(),
        )?),
        Method::Cbf => build_cbf(slave, params, safety)?,
    })
}

#[cfg(feature = "cbf")]
fn build_cbf(
    slave: RobotModel,
    params: ControllerParams,
    safety: &SafetyParams,
) -> Result<Box<dyn SlaveController>, MethodError> {
    Ok(Box::new(telesync_cbf::CbfFilter::with_safety(
        slave,
        params,
        telesync_cbf::CbfParams::default(),
        safety.clone(),
    )?))
}

#[cfg(not(feature = "cbf"))]
fn build_cbf(
    _slave: RobotModel,
    _params: ControllerParams,
    _safety: &SafetyParams,
) -> Result<Box<dyn SlaveController>, MethodError> {
    Err(MethodError::NotBuilt(Method::Cbf))
}
