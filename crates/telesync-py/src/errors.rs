//! Rust errors as Python exceptions: `ValueError` with the Rust message (file and line for
//! scenarios and URDF files), and `telesync.StepError`, a `ValueError`, for a rejected step.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::PyErr;

create_exception!(
    telesync,
    StepError,
    PyValueError,
    "A control step that produced no torque (a non-finite or mis-sized reading, a time that does \
     not increase, a model failure). The controller's state is left as it was before the step."
);

/// Any Rust error as a `ValueError` carrying its message.
pub fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A rejected step as `telesync.StepError`.
pub fn step_error(e: impl std::fmt::Display) -> PyErr {
    StepError::new_err(e.to_string())
}
