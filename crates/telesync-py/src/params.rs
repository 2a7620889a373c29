//! `telesync.ControllerParams`: the controller's constant parameters, the paper's by default,
//! with keyword overrides by field name.

use std::path::Path;

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use telesync_core::control::{ControllerParams as Params, ObstacleDistance, SensitivityScheme};

use crate::convert::{scalar, vector};
use crate::errors::value_error;
use crate::scenario::load_scenario;

/// The field names, in the order `repr` prints them. One place to extend when
/// `telesync_core::control::ControllerParams` gains a field: here, [`get`] and [`set`].
const FIELDS: [&str; 22] = [
    "task_axes",
    "kp",
    "kd",
    "ki",
    "gamma",
    "alpha",
    "rho",
    "mu",
    "joint_limit",
    "joint_center",
    "barrier_margin",
    "period",
    "master_scale",
    "master_offset",
    "master_velocity_filter",
    "obstacle_distance",
    "link_radius",
    "sensitivity_limit",
    "optimal_term",
    "gravity_compensation",
    "sensitivity_scheme",
    "null_space_damping",
];

fn distance_name(d: ObstacleDistance) -> &'static str {
    match d {
        ObstacleDistance::LinkEnd => "link_end",
        ObstacleDistance::ClosestPoint => "closest_point",
    }
}

fn scheme_name(s: SensitivityScheme) -> &'static str {
    match s {
        SensitivityScheme::ImplicitExplicit => "implicit_explicit",
        SensitivityScheme::ImplicitTrapezoid => "implicit_trapezoid",
    }
}

/// The value of field `name` as a Python object (lists for vectors).
fn get<'py>(py: Python<'py>, p: &Params, name: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
    let any = |v: Bound<'py, PyAny>| Ok(Some(v));
    let list = |v: &[f64]| -> PyResult<Option<Bound<'py, PyAny>>> {
        Ok(Some(PyList::new(py, v)?.into_any()))
    };
    match name {
        "task_axes" => any(PyList::new(py, &p.task_axes)?.into_any()),
        "kp" => list(&p.kp),
        "kd" => list(&p.kd),
        "ki" => list(&p.ki),
        "gamma" => list(&p.gamma),
        "alpha" => list(&p.alpha),
        "rho" => list(&p.rho),
        "mu" => list(&p.mu),
        "joint_limit" => list(&p.joint_limit),
        "joint_center" => list(&p.joint_center),
        "master_offset" => list(&p.master_offset),
        "barrier_margin" => any(p.barrier_margin.into_pyobject(py)?.into_any()),
        "period" => any(p.period.into_pyobject(py)?.into_any()),
        "master_scale" => any(p.master_scale.into_pyobject(py)?.into_any()),
        "master_velocity_filter" => any(p.master_velocity_filter.into_pyobject(py)?.into_any()),
        "link_radius" => any(p.link_radius.into_pyobject(py)?.into_any()),
        "sensitivity_limit" => any(p.sensitivity_limit.into_pyobject(py)?.into_any()),
        "null_space_damping" => any(p.null_space_damping.into_pyobject(py)?.into_any()),
        "obstacle_distance" => any(distance_name(p.obstacle_distance)
            .into_pyobject(py)?
            .into_any()),
        "sensitivity_scheme" => any(scheme_name(p.sensitivity_scheme)
            .into_pyobject(py)?
            .into_any()),
        "optimal_term" => any(p.optimal_term.into_pyobject(py)?.to_owned().into_any()),
        "gravity_compensation" => any(p
            .gravity_compensation
            .into_pyobject(py)?
            .to_owned()
            .into_any()),
        _ => Ok(None),
    }
}

/// A per-axis (`len` = m) or per-joint (`len` = n) vector: a number is repeated, a sequence
/// taken as given (its size is checked by `validate`).
fn broadcast(value: &Bound<'_, PyAny>, name: &str, len: usize) -> PyResult<Vec<f64>> {
    match scalar(value) {
        Some(x) => Ok(vec![x; len]),
        None => vector(value, name),
    }
}

fn float(value: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    value
        .extract::<f64>()
        .map_err(|_| PyValueError::new_err(format!("{name}: expected a number")))
}

fn flag(value: &Bound<'_, PyAny>, name: &str) -> PyResult<bool> {
    value
        .extract::<bool>()
        .map_err(|_| PyValueError::new_err(format!("{name}: expected True or False")))
}

/// Sets field `name` from a Python value for an n-joint robot.
fn set(p: &mut Params, n: usize, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
    let m = p.task_dim();
    match name {
        "task_axes" => {
            p.task_axes = value
                .extract::<Vec<usize>>()
                .map_err(|_| PyValueError::new_err("task_axes: expected a list of 0, 1, 2"))?;
        }
        "kp" => p.kp = broadcast(value, name, m)?,
        "kd" => p.kd = broadcast(value, name, m)?,
        "ki" => p.ki = broadcast(value, name, m)?,
        "master_offset" => p.master_offset = broadcast(value, name, m)?,
        "gamma" => p.gamma = broadcast(value, name, n)?,
        "alpha" => p.alpha = broadcast(value, name, n)?,
        "rho" => p.rho = broadcast(value, name, n)?,
        "mu" => p.mu = broadcast(value, name, n)?,
        "joint_limit" => p.joint_limit = broadcast(value, name, n)?,
        "joint_center" => p.joint_center = broadcast(value, name, n)?,
        "barrier_margin" => p.barrier_margin = float(value, name)?,
        "period" => p.period = float(value, name)?,
        "master_scale" => p.master_scale = float(value, name)?,
        "master_velocity_filter" => p.master_velocity_filter = float(value, name)?,
        "link_radius" => p.link_radius = float(value, name)?,
        "sensitivity_limit" => p.sensitivity_limit = float(value, name)?,
        "null_space_damping" => p.null_space_damping = float(value, name)?,
        "optimal_term" => p.optimal_term = flag(value, name)?,
        "gravity_compensation" => p.gravity_compensation = flag(value, name)?,
        "obstacle_distance" => {
            p.obstacle_distance = match value.extract::<String>()?.as_str() {
                "link_end" => ObstacleDistance::LinkEnd,
                "closest_point" => ObstacleDistance::ClosestPoint,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "obstacle_distance: {other:?}, expected \"link_end\" or \"closest_point\""
                    )))
                }
            }
        }
        "sensitivity_scheme" => {
            p.sensitivity_scheme = match value.extract::<String>()?.as_str() {
                "implicit_explicit" => SensitivityScheme::ImplicitExplicit,
                "implicit_trapezoid" => SensitivityScheme::ImplicitTrapezoid,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "sensitivity_scheme: {other:?}, expected \"implicit_explicit\" or \"implicit_trapezoid\""
                    )))
                }
            }
        }
        other => {
            return Err(PyTypeError::new_err(format!(
                "ControllerParams has no field {other:?}; the fields are {}",
                FIELDS.join(", ")
            )))
        }
    }
    Ok(())
}

/// The controller's parameters (gains, Γ, α, ρ, μ, q*, period, master map, options) for an
/// n-joint slave; every field readable as an attribute. Checked against the robot when a
/// `Controller` is built.
#[pyclass(module = "telesync", name = "ControllerParams")]
#[derive(Clone)]
pub struct PyParams {
    pub(crate) params: Params,
    /// Joints the parameters were sized for.
    pub(crate) dof: usize,
}

impl PyParams {
    /// `params` with the keyword overrides applied (task_axes first, so that per-axis numbers
    /// broadcast to the new axes), then validated.
    fn with_overrides(
        mut params: Params,
        dof: usize,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        if let Some(kw) = overrides {
            if let Some(axes) = kw.get_item("task_axes")? {
                set(&mut params, dof, "task_axes", &axes)?;
            }
            for (key, value) in kw.iter() {
                let key: String = key.extract()?;
                if key != "task_axes" {
                    set(&mut params, dof, &key, &value)?;
                }
            }
        }
        params.validate(dof).map_err(value_error)?;
        Ok(Self { params, dof })
    }
}

#[pymethods]
impl PyParams {
    /// The paper's parameters (Table 2, section 6) for a `dof`-joint slave writing in the x-y
    /// plane, with keyword overrides, e.g. `paper(3, kp=800.0, obstacle_distance="closest_point")`.
    /// A number given for a per-axis or per-joint field is repeated.
    #[staticmethod]
    #[pyo3(signature = (dof=3, **overrides))]
    fn paper(dof: usize, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        crate::convert::bounded("dof", dof)?;
        Self::with_overrides(Params::paper(dof), dof, overrides)
    }

    /// The `[controller]` section of a scenario: TOML text (anything with a newline) or a file
    /// path, with keyword overrides. Errors name the file and line.
    #[staticmethod]
    #[pyo3(signature = (scenario, **overrides))]
    fn from_scenario(
        scenario: &Bound<'_, PyAny>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let setup = load_scenario(scenario)?.setup;
        Self::with_overrides(setup.params.clone(), setup.slave.dof(), overrides)
    }

    /// A copy with keyword overrides.
    #[pyo3(signature = (**overrides))]
    fn replace(&self, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Self::with_overrides(self.params.clone(), self.dof, overrides)
    }

    /// Number of joints these parameters are sized for.
    #[getter]
    fn dof(&self) -> usize {
        self.dof
    }

    /// Every field as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for name in FIELDS {
            dict.set_item(name, get(py, &self.params, name)?)?;
        }
        Ok(dict)
    }

    fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        get(py, &self.params, name)?.ok_or_else(|| {
            pyo3::exceptions::PyAttributeError::new_err(format!(
                "ControllerParams has no attribute {name:?}"
            ))
        })
    }

    fn __dir__(&self) -> Vec<&'static str> {
        let mut names = FIELDS.to_vec();
        names.extend(["dof", "paper", "from_scenario", "replace", "to_dict"]);
        names
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.params == other.params && self.dof == other.dof
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let mut parts = vec![format!("dof={}", self.dof)];
        for name in FIELDS {
            let value = get(py, &self.params, name)?.expect("every listed field has a value");
            parts.push(format!("{name}={}", value.repr()?));
        }
        Ok(format!("ControllerParams({})", parts.join(", ")))
    }
}

/// Whether `obj` is TOML text rather than a path.
pub fn is_text(obj: &Bound<'_, PyAny>) -> Option<String> {
    obj.extract::<String>().ok().filter(|s| s.contains('\n'))
}

/// A path from a `str` or `os.PathLike`.
pub fn as_path(obj: &Bound<'_, PyAny>) -> PyResult<std::path::PathBuf> {
    obj.extract::<std::path::PathBuf>()
        .map_err(|_| PyTypeError::new_err("expected TOML text, a path, or a telesync.Scenario"))
        .map(|p| Path::new(&p).to_path_buf())
}
