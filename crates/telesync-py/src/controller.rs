//! `telesync.Controller`: the paper's controller in a Python loop, with the slave's target given
//! directly or produced from a master's joint readings (`telesync.PaperMaster`).

use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadwriteArray1, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use telesync_core::control::{
    ControlInput, Controller as Core, MasterTarget, ObstacleObservation, StepError, TaskTarget,
};
use telesync_core::{Kinematics, PantographMaster};

use crate::convert::{array1, array2, bounded, scalar, vector};
use crate::errors::{step_error, value_error};
use crate::params::PyParams;
use crate::report::StepResult;
use crate::robot::Robot;

/// The paper's 3-DOF master (Fig. 1, eq 17): x = (l2 cos q2 + l3 cos q3) cos q1,
/// y = −(l2 sin q2 + l3 sin q3), z = (l2 cos q2 + l3 cos q3) sin q1.
#[pyclass(module = "telesync")]
#[derive(Clone)]
pub struct PaperMaster {
    pub(crate) master: PantographMaster,
}

#[pymethods]
impl PaperMaster {
    /// Link lengths l2, l3 (m); the paper's 0.25 and 0.26 by default.
    #[new]
    #[pyo3(signature = (l2=0.25, l3=0.26))]
    fn py_new(l2: f64, l3: f64) -> PyResult<Self> {
        if !(l2.is_finite() && l2 > 0.0 && l3.is_finite() && l3 > 0.0) {
            return Err(PyValueError::new_err(format!(
                "master link lengths must be positive and finite, got l2 = {l2}, l3 = {l3}"
            )));
        }
        Ok(Self {
            master: PantographMaster { l2, l3 },
        })
    }

    #[getter]
    fn l2(&self) -> f64 {
        self.master.l2
    }

    #[getter]
    fn l3(&self) -> f64 {
        self.master.l3
    }

    /// End-effector position (3, m) at joint angles `q` (3, rad).
    fn tool_position<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vector(q, "master q")?;
        telesync_core::error::check_vector("master q", &q, 3).map_err(value_error)?;
        Ok(array1(py, self.master.tool_position(&q).as_slice()))
    }

    /// Joint angles (3, rad) that put the end effector at (x, y) in the plane q1 = 0, on the
    /// branch of the paper's initial pose; None if unreachable.
    fn inverse_planar<'py>(
        &self,
        py: Python<'py>,
        x: f64,
        y: f64,
    ) -> Option<Bound<'py, PyArray1<f64>>> {
        self.master.inverse_planar(x, y).map(|q| array1(py, &q))
    }

    fn __repr__(&self) -> String {
        format!("PaperMaster(l2={}, l3={})", self.master.l2, self.master.l3)
    }
}

/// The paper's controller for one slave: τ = Jᵀ F_PID + τ_O with the on-line optimal term.
#[pyclass(module = "telesync")]
pub struct Controller {
    core: Core,
    master: Option<MasterTarget>,
    params: PyParams,
    obstacles: Vec<ObstacleObservation>,
}

/// Obstacles one step reads from Python at most (the controller uses the first
/// `telesync_core::control::MAX_OBSTACLES` and counts the rest as rejected).
const MAX_PY_OBSTACLES: usize = 1024;

impl Controller {
    /// Reads `obstacles` (N × 2 or N × 3 array, or a sequence of (x, y) / (x, y, z)) with radius
    /// `radius` (a number or N numbers, m) and stamp `stamp` (s) into `self.obstacles`.
    fn read_obstacles(
        &mut self,
        obstacles: &Bound<'_, PyAny>,
        radius: &Bound<'_, PyAny>,
        stamp: f64,
    ) -> PyResult<()> {
        self.obstacles.clear();
        let mut push = |k: usize, p: &[f64]| -> PyResult<()> {
            if !(p.len() == 2 || p.len() == 3) {
                return Err(PyValueError::new_err(format!(
                    "obstacle {k}: expected (x, y) or (x, y, z), got {} numbers",
                    p.len()
                )));
            }
            self.obstacles.push(ObstacleObservation {
                position: Vector3::new(p[0], p[1], p.get(2).copied().unwrap_or(0.0)),
                radius: 0.0,
                stamp,
            });
            Ok(())
        };
        if let Ok(array) = obstacles.cast::<PyArray2<f64>>() {
            let [rows, cols] = [array.shape()[0], array.shape()[1]];
            bounded_obstacles(rows)?;
            let data = array.to_vec().map_err(value_error)?;
            for k in 0..rows {
                push(k, &data[k * cols..(k + 1) * cols])?;
            }
        } else {
            let len = obstacles.len().map_err(|_| {
                PyValueError::new_err(
                    "obstacles: expected a sequence of positions or an N × 2/3 array",
                )
            })?;
            bounded_obstacles(len)?;
            for (k, item) in obstacles.try_iter()?.enumerate() {
                push(k, &vector(&item?, "obstacle")?)?;
            }
        }
        match scalar(radius) {
            Some(r) => self.obstacles.iter_mut().for_each(|o| o.radius = r),
            None => {
                let radii = vector(radius, "obstacle_radius")?;
                if radii.len() != self.obstacles.len() {
                    return Err(PyValueError::new_err(format!(
                        "obstacle_radius: {} radii for {} obstacles",
                        radii.len(),
                        self.obstacles.len()
                    )));
                }
                for (o, r) in self.obstacles.iter_mut().zip(radii) {
                    o.radius = r;
                }
            }
        }
        Ok(())
    }

    /// `out` as a writable, contiguous float64 array of n entries, borrowed for the step.
    fn torque_output<'py>(&self, out: &Bound<'py, PyAny>) -> PyResult<PyReadwriteArray1<'py, f64>> {
        let n = self.core.model().dof();
        let array = out.cast::<PyArray1<f64>>().map_err(|_| {
            PyValueError::new_err(format!(
                "tau_out: expected a 1-D float64 numpy array of {n} entries"
            ))
        })?;
        let mut out = array
            .try_readwrite()
            .map_err(|e| PyValueError::new_err(format!("tau_out: not writable ({e})")))?;
        match out.as_slice_mut() {
            Ok(slice) if slice.len() == n => Ok(out),
            Ok(slice) => Err(PyValueError::new_err(format!(
                "tau_out: {} entries, the robot has {n} joints",
                slice.len()
            ))),
            Err(e) => Err(PyValueError::new_err(format!("tau_out: {e}"))),
        }
    }

    /// A task-space vector of m entries into a `TaskTarget` slot.
    fn task_vector(&self, obj: &Bound<'_, PyAny>, what: &'static str) -> PyResult<[f64; 3]> {
        let x = vector(obj, what)?;
        let m = self.params.params.task_dim();
        if x.len() != m {
            return Err(step_error(StepError::SizeMismatch {
                what,
                given: x.len(),
                required: m,
            }));
        }
        let mut out = [0.0; 3];
        out[..m].copy_from_slice(&x);
        Ok(out)
    }
}

fn bounded_obstacles(len: usize) -> PyResult<()> {
    if len > MAX_PY_OBSTACLES {
        return Err(PyValueError::new_err(format!(
            "obstacles: {len} given, at most {MAX_PY_OBSTACLES} are accepted"
        )));
    }
    Ok(())
}

#[pymethods]
impl Controller {
    /// A controller for `robot` with `params` (the paper's for the robot's joints if None).
    /// With `master=None` each step takes the slave's target directly; with a `PaperMaster`
    /// it takes the master's joint readings, mapped by the parameters' scale and offset, the
    /// target velocity estimated from successive readings. Raises ValueError for parameters
    /// that do not fit the robot.
    #[new]
    #[pyo3(signature = (robot, params=None, master=None))]
    fn py_new(
        robot: PyRef<'_, Robot>,
        params: Option<PyRef<'_, PyParams>>,
        master: Option<PyRef<'_, PaperMaster>>,
    ) -> PyResult<Self> {
        let n = robot.model.dof();
        let params = match params {
            Some(p) => p.clone(),
            None => PyParams {
                params: telesync_core::control::ControllerParams::paper(n),
                dof: n,
            },
        };
        let core = Core::new(robot.model.clone(), params.params.clone()).map_err(value_error)?;
        let master = master.map(|m| MasterTarget::new(Box::new(m.master), &params.params));
        Ok(Self {
            core,
            master,
            params,
            obstacles: Vec::with_capacity(telesync_core::control::MAX_OBSTACLES),
        })
    }

    /// One control tick at time `t` (s, increasing) with the slave's joint positions `q` and
    /// velocities `v` (n). Give `target` (m task axes, m) and optionally `target_velocity`
    /// (m/s, zero if omitted) without a master, or `master_q` (3, rad) with one. `obstacles`:
    /// positions (x, y) or (x, y, z), or an N × 2/3 array (m), radius `obstacle_radius` (m, a
    /// number or one per obstacle), seen at `obstacle_stamp` (s, `t` if None). With `tau_out`
    /// (a writable float64 array of n entries, e.g. MuJoCo's `data.ctrl`) the torque is also
    /// written into it, in place.
    ///
    /// Raises `StepError` for a reading the controller rejects (non-finite, wrong size, time not
    /// increasing, a model failure at that state); the controller's state, the master's
    /// velocity estimate and `tau_out` are then unchanged.
    #[pyo3(signature = (t, q, v, *, target=None, target_velocity=None, master_q=None, obstacles=None, obstacle_radius=None, obstacle_stamp=None, tau_out=None))]
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        t: f64,
        q: &Bound<'_, PyAny>,
        v: &Bound<'_, PyAny>,
        target: Option<&Bound<'_, PyAny>>,
        target_velocity: Option<&Bound<'_, PyAny>>,
        master_q: Option<&Bound<'_, PyAny>>,
        obstacles: Option<&Bound<'_, PyAny>>,
        obstacle_radius: Option<&Bound<'_, PyAny>>,
        obstacle_stamp: Option<f64>,
        tau_out: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<StepResult> {
        let q = vector(q, "slave q")?;
        let v = vector(v, "slave v")?;
        let mut tau_out = tau_out.map(|out| self.torque_output(out)).transpose()?;
        match obstacles {
            Some(o) => {
                let py = o.py();
                let zero = 0.0f64.into_pyobject(py)?.into_any();
                self.read_obstacles(
                    o,
                    obstacle_radius.unwrap_or(&zero),
                    obstacle_stamp.unwrap_or(t),
                )?
            }
            None => self.obstacles.clear(),
        }
        let (target, reading) = match (&self.master, master_q, target) {
            (Some(_), Some(_), Some(_)) | (None, Some(_), _) => {
                return Err(PyValueError::new_err(
                    "master_q is for a controller built with a master; give target (and target_velocity) otherwise, not both",
                ))
            }
            (Some(_), None, _) => {
                return Err(PyValueError::new_err(
                    "this controller was built with a master: give master_q",
                ))
            }
            (None, None, None) => {
                return Err(PyValueError::new_err(
                    "give target (m task-space entries, m): this controller has no master",
                ))
            }
            (None, None, Some(position)) => {
                let position = self.task_vector(position, "target position")?;
                let velocity = match target_velocity {
                    Some(v) => self.task_vector(v, "target velocity")?,
                    None => [0.0; 3],
                };
                (TaskTarget { position, velocity }, None)
            }
            (Some(master), Some(master_q), None) => {
                let master_q = vector(master_q, "master q")?;
                // Nothing changes until the controller has accepted the step.
                let reading = master.propose(t, &master_q).map_err(step_error)?;
                (reading.target, Some(reading))
            }
        };
        let report = self
            .core
            .step(&ControlInput {
                time: t,
                q: &q,
                v: &v,
                target,
                obstacles: &self.obstacles,
            })
            .map_err(step_error)?;
        if let (Some(master), Some(reading)) = (&mut self.master, reading) {
            master.commit(&reading);
        }
        if let Some(out) = &mut tau_out {
            out.as_slice_mut()
                .map_err(|e| PyValueError::new_err(format!("tau_out: {e}")))?
                .copy_from_slice(report.tau.as_slice());
        }
        Ok(StepResult {
            report: report.clone(),
            task_dim: self.params.params.task_dim(),
        })
    }

    /// Back to the initial state: q_I = 0, τ_O = 0, S = 0, the master's velocity history
    /// forgotten.
    fn reset(&mut self) {
        self.core.reset();
        if let Some(m) = &mut self.master {
            m.reset();
        }
    }

    /// Switches the optimal term on or off (off sets τ_O = 0; on restarts S from 0).
    fn set_optimal_term(&mut self, on: bool) {
        self.core.set_optimal_term(on);
        self.params.params.optimal_term = on;
    }

    /// Whether the optimal term runs.
    #[getter]
    fn optimal_term(&self) -> bool {
        self.core.params().optimal_term
    }

    /// The parameters the controller was built with.
    #[getter]
    fn params(&self) -> PyParams {
        self.params.clone()
    }

    /// Number of slave joints n.
    #[getter]
    fn dof(&self) -> usize {
        self.core.model().dof()
    }

    /// Number of task axes m.
    #[getter]
    fn task_dim(&self) -> usize {
        self.params.params.task_dim()
    }

    /// The internal state: `q_i` (m, the PID's error integral, m·s), `tau_o` (n, N·m), `S`
    /// ((2n + m) × n, ∂ξ/∂τ_O), `ticks` (steps taken); with a master, `master_time` (s, the
    /// last reading the estimator took, None before the first) and `master_velocity` (m, m/s,
    /// its target-velocity estimate), both None without a master.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.core.state();
        let dict = PyDict::new(py);
        dict.set_item("q_i", array1(py, s.error_integral.as_slice()))?;
        dict.set_item("tau_o", array1(py, s.tau_o.as_slice()))?;
        let sens = self.core.sensitivities();
        dict.set_item(
            "S",
            array2(py, sens.nrows(), sens.ncols(), |r, c| sens[(r, c)]),
        )?;
        dict.set_item("ticks", s.ticks)?;
        let m = self.params.params.task_dim();
        let (time, velocity) = match &self.master {
            Some(master) => (
                master.last_reading().map(|(t, _)| t),
                Some(array1(py, &master.velocity_estimate()[..m])),
            ),
            None => (None, None),
        };
        dict.set_item("master_time", time)?;
        dict.set_item("master_velocity", velocity)?;
        Ok(dict)
    }

    fn __repr__(&self) -> String {
        format!(
            "Controller(dof={}, task_axes={:?}, optimal_term={}, master={})",
            self.core.model().dof(),
            self.params.params.task_axes,
            self.core.params().optimal_term,
            if self.master.is_some() {
                "PaperMaster"
            } else {
                "None"
            }
        )
    }
}

/// telesync's simulated slave: q̈ = M⁻¹(τ − C q̇ − B q̇ − G) integrated by RK4 with the torque
/// held, as in the experiment.
#[pyclass(module = "telesync")]
pub struct Plant {
    plant: telesync_sim::Plant,
}

#[pymethods]
impl Plant {
    /// A plant of `robot` at rest at `q0` (n, rad).
    #[new]
    fn py_new(robot: PyRef<'_, Robot>, q0: &Bound<'_, PyAny>) -> PyResult<Self> {
        let q0 = vector(q0, "q0")?;
        robot
            .model
            .check_joint_vector("q0", &q0)
            .map_err(value_error)?;
        Ok(Self {
            plant: telesync_sim::Plant::new(robot.model.clone(), &q0),
        })
    }

    /// Joint positions (n, rad).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.plant.q.as_slice())
    }

    /// Joint velocities (n, rad/s).
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.plant.v.as_slice())
    }

    /// Advances by `duration` (s) in `substeps` RK4 steps with the torque `tau` (n, N·m) held.
    #[pyo3(signature = (tau, duration, substeps=1))]
    fn advance(&mut self, tau: &Bound<'_, PyAny>, duration: f64, substeps: usize) -> PyResult<()> {
        let tau = vector(tau, "tau")?;
        self.plant
            .model()
            .check_joint_vector("tau", &tau)
            .map_err(value_error)?;
        if !(duration.is_finite() && duration > 0.0) {
            return Err(PyValueError::new_err(format!(
                "duration {duration} s: expected a positive number"
            )));
        }
        bounded("substeps", substeps)?;
        if substeps == 0 {
            return Err(PyValueError::new_err("substeps: expected at least 1"));
        }
        self.plant
            .advance(&tau, duration, substeps)
            .map_err(value_error)
    }
}
