//! `telesync.StepResult`: a step's `StepReport`, every field readable by name.
//!
//! The field list is the one place to extend when `telesync_core::control::StepReport` gains a
//! field: a name in [`FIELDS`], an arm in [`field`], and a getter that calls it. Each field is a
//! real attribute (a getter), not a `__getattr__` fallback: reading one costs a call, not a
//! failed lookup first.

use pyo3::exceptions::PyAttributeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use telesync_core::control::{ResetReason, StepReport, StepStatus};

use crate::convert::array1;

/// The report's fields as Python sees them, in `repr` order.
pub const FIELDS: [&str; 26] = [
    "tau",
    "tau_o",
    "target",
    "target_velocity",
    "tool",
    "error",
    "error_norm",
    "objective",
    "gradient",
    "clearance",
    "saturated_joints",
    "limit_violation",
    "max_abs_sensitivity",
    "sensitivity_clamped",
    "obstacles_used",
    "obstacles_rejected",
    "oldest_obstacle_age",
    "step_interval",
    "status",
    "reset_reason",
    "guarded_joints",
    "guard_command_scale",
    "guard_saturated",
    "tau_o_at_bound",
    "optimal_term_resets",
    "constraints_relaxed",
];

/// The step's status as a name: what acted besides the paper's law.
fn status_name(status: StepStatus) -> &'static str {
    match status {
        StepStatus::Normal => "normal",
        StepStatus::LimitGuardActive => "limit_guard_active",
        StepStatus::OptimalTermReset(_) => "optimal_term_reset",
        StepStatus::OptimalTermHeld => "optimal_term_held",
    }
}

/// Why the divergence monitor reset the optimal term in this step, if it did.
fn reset_reason(status: StepStatus) -> Option<&'static str> {
    match status {
        StepStatus::OptimalTermReset(reason) => Some(match reason {
            ResetReason::SensitivityClamped => "sensitivity_clamped",
            ResetReason::OptimalTermPinned => "optimal_term_pinned",
            ResetReason::ObjectiveRising => "objective_rising",
            ResetReason::NonFinite => "non_finite",
        }),
        _ => None,
    }
}

/// Field `name` of `r` (task-space fields cut to the m task axes), or None for an unknown name.
pub fn field<'py>(
    py: Python<'py>,
    r: &StepReport,
    m: usize,
    name: &str,
) -> PyResult<Option<Bound<'py, PyAny>>> {
    let vector = |x: &[f64]| Ok(Some(array1(py, x).into_any()));
    let number = |x: f64| Ok(Some(x.into_pyobject(py)?.into_any()));
    let count = |x: usize| Ok(Some(x.into_pyobject(py)?.into_any()));
    let flag = |x: bool| Ok(Some(x.into_pyobject(py)?.to_owned().into_any()));
    let text = |x: Option<&str>| Ok(Some(x.into_pyobject(py)?.into_any()));
    match name {
        "tau" => vector(r.tau.as_slice()),
        "tau_o" => vector(r.tau_o.as_slice()),
        "target" => vector(&r.target[..m]),
        "target_velocity" => vector(&r.target_velocity[..m]),
        "tool" => vector(&r.tool[..m]),
        "error" => vector(&r.error[..m]),
        "error_norm" => number(r.error_norm),
        "objective" => number(r.objective),
        "gradient" => vector(r.gradient.as_slice()),
        "clearance" => vector(r.clearance.as_slice()),
        "saturated_joints" => count(r.saturated_joints),
        "limit_violation" => flag(r.limit_violation),
        "max_abs_sensitivity" => number(r.max_abs_sensitivity),
        "sensitivity_clamped" => flag(r.sensitivity_clamped),
        "obstacles_used" => count(r.obstacles_used),
        "obstacles_rejected" => count(r.obstacles_rejected),
        "oldest_obstacle_age" => number(r.oldest_obstacle_age),
        "step_interval" => number(r.step_interval),
        "status" => text(Some(status_name(r.status))),
        "reset_reason" => text(reset_reason(r.status)),
        "guarded_joints" => count(r.guarded_joints),
        "guard_command_scale" => number(r.guard_command_scale),
        "guard_saturated" => flag(r.guard_saturated),
        "tau_o_at_bound" => count(r.tau_o_at_bound),
        "optimal_term_resets" => Ok(Some(r.optimal_term_resets.into_pyobject(py)?.into_any())),
        "constraints_relaxed" => flag(r.constraints_relaxed),
        _ => Ok(None),
    }
}

/// What one control step returned: `tau` (n, N·m, finite and within the effort limits, the
/// torque to apply), `tau_o` (n, N·m), `target`, `target_velocity`, `tool`, `error` (m task
/// axes, m, m/s), `error_norm` (m), `objective` (I_a), `gradient` (n, ∇_τO I_a),
/// `clearance` (n, m), `saturated_joints`, `limit_violation`, `max_abs_sensitivity`,
/// `sensitivity_clamped`, `obstacles_used`, `obstacles_rejected`, `oldest_obstacle_age` (s),
/// `step_interval` (s), and the safety layer's flags: `status` ("normal",
/// "limit_guard_active", "optimal_term_reset", "optimal_term_held"), `reset_reason` (None or
/// why the divergence monitor reset τ_O), `guarded_joints`, `guard_command_scale`,
/// `guard_saturated`, `tau_o_at_bound`, `optimal_term_resets`, `constraints_relaxed`. Arrays
/// are new numpy arrays on each access.
#[pyclass(module = "telesync", frozen)]
pub struct StepResult {
    pub(crate) report: StepReport,
    pub(crate) task_dim: usize,
}

/// The Python class's methods: a getter for each named field (each through [`field`]), then
/// `to_dict` and `repr`. One `#[pymethods]` block, so the getters are generated with the rest.
macro_rules! step_result_methods {
    ($($name:ident),* $(,)?) => {
        #[pymethods]
        impl StepResult {
            $(
                #[getter]
                fn $name<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
                    self.get(py, stringify!($name))
                }
            )*

            /// Every field as a dict.
            fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                let dict = PyDict::new(py);
                for name in FIELDS {
                    dict.set_item(name, self.get(py, name)?)?;
                }
                Ok(dict)
            }

            fn __repr__(&self) -> String {
                let r = &self.report;
                format!(
                    "StepResult(tau={:?}, tau_o={:?}, error_norm={:.3e} m, objective={:.4e}, saturated_joints={}, limit_violation={}, status={:?})",
                    r.tau.as_slice(),
                    r.tau_o.as_slice(),
                    r.error_norm,
                    r.objective,
                    r.saturated_joints,
                    r.limit_violation,
                    status_name(r.status)
                )
            }
        }
    };
}

step_result_methods!(
    tau,
    tau_o,
    target,
    target_velocity,
    tool,
    error,
    error_norm,
    objective,
    gradient,
    clearance,
    saturated_joints,
    limit_violation,
    max_abs_sensitivity,
    sensitivity_clamped,
    obstacles_used,
    obstacles_rejected,
    oldest_obstacle_age,
    step_interval,
    status,
    reset_reason,
    guarded_joints,
    guard_command_scale,
    guard_saturated,
    tau_o_at_bound,
    optimal_term_resets,
    constraints_relaxed,
);

impl StepResult {
    fn get<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        field(py, &self.report, self.task_dim, name)?
            .ok_or_else(|| PyAttributeError::new_err(format!("StepResult has no field {name:?}")))
    }
}
