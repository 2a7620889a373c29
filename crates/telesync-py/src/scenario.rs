//! `telesync.Scenario`: a scenario's parts a Python loop needs (slave, parameters, the master's
//! target and the obstacles as functions of time), and `telesync.run`, the whole experiment.

use std::path::Path;

use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use telesync_core::control::MasterMap;
use telesync_core::Kinematics;
use telesync_sim::scenario::bounds::MAX_TICKS;
use telesync_sim::scenario::{ExperimentSetup, Scenario as SimScenario};

use crate::controller::PaperMaster;
use crate::convert::{array1, array2, vector_up_to};
use crate::errors::value_error;
use crate::params::{as_path, is_text, PyParams};
use crate::robot::Robot;

/// The embedded default scenario's TOML text (the paper's experiment).
pub fn default_text() -> &'static str {
    telesync_sim::scenario::PAPER_SCENARIO
}

/// A parsed and built scenario with its text.
pub struct Loaded {
    pub text: String,
    pub setup: ExperimentSetup,
}

/// Parses TOML text (named `source` in errors) and builds it: the one place that calls the
/// simulator's scenario reader.
fn parse(text: &str, source: &Path) -> PyResult<Loaded> {
    let scenario = SimScenario::parse(text, source).map_err(value_error)?;
    let setup = scenario.build().map_err(value_error)?;
    Ok(Loaded {
        text: text.to_string(),
        setup,
    })
}

/// A scenario from TOML text (anything with a newline), a path, or a `telesync.Scenario`.
pub fn load_scenario(obj: &Bound<'_, PyAny>) -> PyResult<Loaded> {
    if let Ok(s) = obj.cast::<Scenario>() {
        let s = s.borrow();
        return Ok(Loaded {
            text: s.text.clone(),
            setup: s.setup.clone(),
        });
    }
    if let Some(text) = is_text(obj) {
        return parse(&text, Path::new("<scenario text>"));
    }
    let path = as_path(obj)?;
    let text = std::fs::read_to_string(&path)
        .map_err(|e| value_error(format!("{}: cannot read the scenario: {e}", path.display())))?;
    parse(&text, &path)
}

/// A scenario, checked and built: its slave, controller parameters, the master's motion and
/// the obstacles' paths. Times in s, positions in m in the slave's base frame.
#[pyclass(module = "telesync")]
pub struct Scenario {
    text: String,
    setup: ExperimentSetup,
    map: MasterMap,
}

impl Scenario {
    fn from_loaded(Loaded { text, setup }: Loaded) -> Self {
        let map = MasterMap::from_params(&setup.params);
        Self { text, setup, map }
    }
}

#[pymethods]
impl Scenario {
    /// A scenario from TOML text (anything with a newline) or a file path; the default (the
    /// paper's experiment) with no argument. Raises ValueError with the file and line of a bad
    /// value.
    #[new]
    #[pyo3(signature = (source=None))]
    fn py_new(source: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        Ok(Self::from_loaded(match source {
            Some(obj) => load_scenario(obj)?,
            None => parse(default_text(), Path::new("<embedded paper scenario>"))?,
        }))
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.setup.name.clone()
    }

    /// The scenario's TOML text.
    #[getter]
    fn text(&self) -> String {
        self.text.clone()
    }

    /// Length of the run (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.setup.duration
    }

    /// The initial transient left out of the error statistics (s).
    #[getter]
    fn transient(&self) -> f64 {
        self.setup.transient
    }

    /// Control period (s).
    #[getter]
    fn period(&self) -> f64 {
        self.setup.params.period
    }

    /// Plant integration steps per control period.
    #[getter]
    fn substeps(&self) -> usize {
        self.setup.substeps
    }

    /// Obstacle camera frame rate (Hz).
    #[getter]
    fn camera_rate(&self) -> f64 {
        self.setup.camera.rate_hz
    }

    /// The slave's joint positions at t = 0 (n, rad).
    #[getter]
    fn initial_q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.setup.slave_q0)
    }

    /// The slave robot.
    fn robot(&self) -> Robot {
        Robot::new(self.setup.slave.clone())
    }

    /// The controller parameters.
    fn controller_params(&self) -> PyParams {
        PyParams {
            params: self.setup.params.clone(),
            dof: self.setup.slave.dof(),
        }
    }

    /// The scenario's master (eq 17 with its link lengths).
    fn master(&self) -> PaperMaster {
        PaperMaster {
            master: self.setup.master,
        }
    }

    /// The master's joint readings at time `t` (3, rad), as the simulated operator moves it;
    /// None where the operator's point is out of the master's reach (hold the last reading).
    fn master_q<'py>(&self, py: Python<'py>, t: f64) -> Option<Bound<'py, PyArray1<f64>>> {
        self.setup.operator.joints(t).map(|q| array1(py, &q))
    }

    /// The slave's target on the task axes at time `t` (m entries, m): the master's tool
    /// position mapped by X = scale · X_M + offset. Its velocity is what `Controller` with a
    /// master estimates from successive readings.
    fn target<'py>(&self, py: Python<'py>, t: f64) -> Option<Bound<'py, PyArray1<f64>>> {
        let q = self.setup.operator.joints(t)?;
        let x = self.map.target(&self.setup.master.tool_position(&q));
        Some(array1(py, &x[..self.map.dim]))
    }

    /// True obstacle centres at time `t` (k × 3, m).
    fn obstacles<'py>(&self, py: Python<'py>, t: f64) -> Bound<'py, PyArray2<f64>> {
        let centres: Vec<_> = self.setup.obstacles.iter().map(|o| o.position(t)).collect();
        array2(py, centres.len(), 3, |r, c| centres[r][c])
    }

    /// The master's joint readings at each of `times` (T, s): T × 3 (rad), a row of NaN where
    /// the operator's point is out of the master's reach. One call for a whole run.
    fn master_q_path<'py>(
        &self,
        py: Python<'py>,
        times: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let times = read_times(times)?;
        let rows: Vec<[f64; 3]> = times
            .iter()
            .map(|&t| self.setup.operator.joints(t).unwrap_or([f64::NAN; 3]))
            .collect();
        Ok(array2(py, rows.len(), 3, |r, c| rows[r][c]))
    }

    /// The slave's target on the task axes at each of `times` (T, s): T × m (m), a row of NaN
    /// where the master cannot reach the operator's point.
    fn target_path<'py>(
        &self,
        py: Python<'py>,
        times: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let times = read_times(times)?;
        let m = self.map.dim;
        let rows: Vec<[f64; 3]> = times
            .iter()
            .map(|&t| match self.setup.operator.joints(t) {
                Some(q) => self.map.target(&self.setup.master.tool_position(&q)),
                None => [f64::NAN; 3],
            })
            .collect();
        Ok(array2(py, rows.len(), m, |r, c| rows[r][c]))
    }

    /// True obstacle centres at each of `times` (T, s): T × k × 3 (m).
    fn obstacle_path<'py>(
        &self,
        py: Python<'py>,
        times: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let times = read_times(times)?;
        let k = self.setup.obstacles.len();
        let data: Vec<f64> = times
            .iter()
            .flat_map(|&t| self.setup.obstacles.iter().map(move |o| o.position(t)))
            .flat_map(|p| [p.x, p.y, p.z])
            .collect();
        PyArray1::from_vec(py, data).reshape([times.len(), k, 3])
    }

    /// Obstacle radii (k, m).
    #[getter]
    fn obstacle_radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let r: Vec<f64> = self.setup.obstacles.iter().map(|o| o.radius).collect();
        array1(py, &r)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario({:?}, duration={} s, dof={}, obstacles={})",
            self.setup.name,
            self.setup.duration,
            self.setup.slave.dof(),
            self.setup.obstacles.len()
        )
    }
}

/// Times (s) for a path: finite, at most a scenario's tick bound.
fn read_times(times: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let times = vector_up_to(times, "times", MAX_TICKS)?;
    if let Some((k, t)) = times.iter().enumerate().find(|(_, t)| !t.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "times[{k}] is not finite ({t})"
        )));
    }
    Ok(times)
}

/// The default scenario's TOML text (the paper's experiment), to edit and pass back.
#[pyfunction]
pub fn default_scenario() -> &'static str {
    default_text()
}

/// Runs a scenario (a `Scenario`, TOML text or a path; the default if None) once, with the
/// optimal term on or off, with the scenario's camera or `camera` ("vision" or
/// "true_position"). Returns (summary dict, log dict of numpy arrays with the columns of
/// log.csv). The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (scenario=None, *, optimal=true, camera=None))]
pub fn run<'py>(
    py: Python<'py>,
    scenario: Option<&Bound<'py, PyAny>>,
    optimal: bool,
    camera: Option<String>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let mut setup = match scenario {
        Some(obj) => load_scenario(obj)?,
        None => parse(default_text(), Path::new("<embedded paper scenario>"))?,
    }
    .setup;
    if let Some(mode) = camera {
        crate::run::check_camera(&mode)?;
        setup.camera.mode = mode;
    }
    let (summary, log) = py.detach(|| crate::run::run_experiment(setup, optimal));
    let summary = summary.map_err(pyo3::exceptions::PyRuntimeError::new_err)?;
    let summary = crate::convert::json_to_py(py, &summary)?;
    Ok((summary, log.into_dict(py)?))
}
