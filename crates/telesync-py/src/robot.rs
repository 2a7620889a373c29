//! `telesync.Robot`: a serial chain's kinematics and dynamics, the quantities `telesync model`
//! prints.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use telesync_core::dynamics::{
    bias_at_kinematics, forward_dynamics_at_kinematics, gravity_at_kinematics,
    kinetic_energy_from_mass_matrix, mass_matrix_at_kinematics, potential_energy_at_kinematics,
};
use telesync_core::kinematics::{forward_kinematics, tool_jacobian};
use telesync_core::{RobotData, RobotModel};
use telesync_urdf::LoadOptions;

use crate::convert::{array1, array2, vector};
use crate::errors::value_error;

/// A serial chain from a base link to a tool link: its model and the buffers its algorithms
/// write. SI units: rad, m, kg, N·m, s; `q`, `v`, `tau` have `dof` entries.
#[pyclass(module = "telesync")]
pub struct Robot {
    pub(crate) model: RobotModel,
    data: RobotData<f64>,
}

impl Robot {
    pub fn new(model: RobotModel) -> Self {
        let data = RobotData::new(&model);
        Self { model, data }
    }

    /// A joint-space vector of this robot: `dof` finite entries.
    fn joint_vector(&self, obj: &Bound<'_, PyAny>, what: &'static str) -> PyResult<Vec<f64>> {
        let x = vector(obj, what)?;
        self.model
            .check_joint_vector(what, &x)
            .map_err(value_error)?;
        Ok(x)
    }

    /// Forward kinematics at q.
    fn at(&mut self, q: &Bound<'_, PyAny>) -> PyResult<()> {
        let q = self.joint_vector(q, "q")?;
        forward_kinematics(&self.model, &mut self.data, &q);
        Ok(())
    }

    /// The built-in robots, as the scenarios name them (`builtin:slave_planar3`, `builtin:arm7`).
    pub fn builtin_model(name: &str) -> PyResult<RobotModel> {
        match name {
            "slave_planar3" => telesync_urdf::load_str(
                telesync_sim::scenario::SLAVE_PLANAR3_URDF,
                Path::new("builtin:slave_planar3"),
                &LoadOptions {
                    base: Some("base".into()),
                    tool: "tool".into(),
                    gravity: Vector3::new(0.0, -9.81, 0.0),
                },
            )
            .map_err(value_error),
            "arm7" => Ok(telesync_sim::robots::arm7()),
            other => Err(PyValueError::new_err(format!(
                "no built-in robot {other:?}: expected \"slave_planar3\" or \"arm7\""
            ))),
        }
    }
}

#[pymethods]
impl Robot {
    /// Loads the chain from `base` (the root of the tool's tree if None) to `tool` from a URDF
    /// file, under `gravity` (m/s², in the base frame). Raises ValueError naming the file and
    /// line of a malformed file.
    #[staticmethod]
    #[pyo3(signature = (path, tool, base=None, gravity=(0.0, 0.0, -9.81)))]
    fn from_urdf(
        path: PathBuf,
        tool: String,
        base: Option<String>,
        gravity: (f64, f64, f64),
    ) -> PyResult<Self> {
        let options = LoadOptions {
            base,
            tool,
            gravity: Vector3::new(gravity.0, gravity.1, gravity.2),
        };
        Ok(Self::new(
            telesync_urdf::load_file(path, &options).map_err(value_error)?,
        ))
    }

    /// A robot telesync ships: "slave_planar3" (the paper's slave, gravity (0, −9.81, 0)) or
    /// "arm7" (a Franka Panda, tool panda_link8, gravity (0, 0, −9.81)).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        Ok(Self::new(Self::builtin_model(name)?))
    }

    /// Number of joints n.
    #[getter]
    fn dof(&self) -> usize {
        self.model.dof()
    }

    /// Robot name from the URDF.
    #[getter]
    fn name(&self) -> String {
        self.model.name.clone()
    }

    /// Joint names from base to tool.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Lower joint limits (n, rad or m; −inf where none).
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let x: Vec<f64> = self.model.joints.iter().map(|j| j.limits.lower).collect();
        array1(py, &x)
    }

    /// Upper joint limits (n, rad or m; +inf where none).
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let x: Vec<f64> = self.model.joints.iter().map(|j| j.limits.upper).collect();
        array1(py, &x)
    }

    /// Effort limits (n, N·m or N; +inf where none).
    #[getter]
    fn effort<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let x: Vec<f64> = self.model.effort_limits().collect();
        array1(py, &x)
    }

    /// Viscous joint friction B (n, N·m·s/rad).
    #[getter]
    fn damping<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let x: Vec<f64> = self.model.joints.iter().map(|j| j.damping).collect();
        array1(py, &x)
    }

    /// Reflected rotor inertia on each joint (n, kg·m²), included in the mass matrix.
    #[getter]
    fn armature<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let x: Vec<f64> = self.model.joints.iter().map(|j| j.armature).collect();
        array1(py, &x)
    }

    /// Gravitational acceleration in the base frame (3, m/s²).
    #[getter]
    fn gravity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, self.model.gravity.as_slice())
    }

    /// Tool position in the base frame (3, m).
    fn tool_position<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.at(q)?;
        Ok(array1(py, self.data.tool_position.as_slice()))
    }

    /// Positional Jacobian of the tool point, ∂p/∂q (3 × n, m/rad).
    fn jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.at(q)?;
        tool_jacobian(&self.model, &mut self.data);
        let j = &self.data.jacobian;
        Ok(array2(py, 3, j.ncols(), |r, c| j[(r, c)]))
    }

    /// Far end of each link in the base frame (n × 3, m): row i is where joint i's link ends.
    fn link_end_positions<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.at(q)?;
        let ends = &self.data.link_end;
        Ok(array2(py, ends.len(), 3, |r, c| ends[r][c]))
    }

    /// Joint-space mass matrix M(q) (n × n, kg·m²), rotor inertia on the diagonal.
    fn mass_matrix<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.at(q)?;
        mass_matrix_at_kinematics(&self.model, &mut self.data);
        let m = &self.data.mass_matrix;
        Ok(array2(py, m.nrows(), m.ncols(), |r, c| m[(r, c)]))
    }

    /// Bias forces C(q, v) v + B v + G(q) (n, N·m): Coriolis and centrifugal, viscous friction
    /// and gravity, so that M q̈ + bias = τ.
    fn bias<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = self.joint_vector(v, "v")?;
        self.at(q)?;
        bias_at_kinematics(&self.model, &mut self.data, &v);
        Ok(array1(py, self.data.tau.as_slice()))
    }

    /// Gravity torque G(q) (n, N·m).
    fn gravity_torque<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        self.at(q)?;
        gravity_at_kinematics(&self.model, &mut self.data);
        Ok(array1(py, self.data.tau.as_slice()))
    }

    /// Joint accelerations q̈ = M⁻¹(τ − C v − B v − G) (n, rad/s²).
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        v: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = self.joint_vector(v, "v")?;
        let tau = self.joint_vector(tau, "tau")?;
        let q = self.joint_vector(q, "q")?;
        forward_kinematics(&self.model, &mut self.data, &q);
        forward_dynamics_at_kinematics(&self.model, &mut self.data, &q, &v, &tau)
            .map_err(value_error)?;
        Ok(array1(py, self.data.qdd.as_slice()))
    }

    /// Kinetic energy ½ vᵀ M(q) v (J), rotor inertia included.
    fn kinetic_energy(&mut self, q: &Bound<'_, PyAny>, v: &Bound<'_, PyAny>) -> PyResult<f64> {
        let v = self.joint_vector(v, "v")?;
        self.at(q)?;
        mass_matrix_at_kinematics(&self.model, &mut self.data);
        Ok(kinetic_energy_from_mass_matrix(&self.data, &v))
    }

    /// Potential energy of the bodies in gravity (J).
    fn potential_energy(&mut self, q: &Bound<'_, PyAny>) -> PyResult<f64> {
        self.at(q)?;
        Ok(potential_energy_at_kinematics(&self.model, &self.data))
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot({:?}, dof={}, base={:?}, tool={:?}, gravity={:?})",
            self.model.name,
            self.model.dof(),
            self.model.base,
            self.model.tool,
            self.model.gravity.as_slice()
        )
    }
}
