//! The whole experiment from Python: one run of a scenario, its summary as JSON and its per-tick
//! log as columns (the columns of `log.csv`, [`telesync_sim::LogColumns`]).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use telesync_sim::scenario::{ExperimentSetup, CAMERA_MODES};
use telesync_sim::{Experiment, LogColumns, TickRecord};

use crate::convert::array1;

/// Refuses a camera mode the scenario module does not know.
pub fn check_camera(mode: &str) -> PyResult<()> {
    if CAMERA_MODES.contains(&mode) {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "camera {mode:?}: expected \"vision\" or \"true_position\""
        )))
    }
}

/// The per-tick log as named columns.
pub struct Log {
    layout: LogColumns,
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Log {
    /// The columns of `log.csv` for n joints, the task axes and k obstacles, `ticks` rows.
    fn new(n: usize, task_axes: &[usize], obstacles: usize, ticks: usize) -> Self {
        let layout = LogColumns::new(n, task_axes, obstacles);
        let names = layout.names();
        let columns = vec![Vec::with_capacity(ticks); names.len()];
        Self {
            layout,
            names,
            columns,
        }
    }

    /// Appends one tick; NaN where `log.csv` has an empty cell (no measurement held).
    fn row(&mut self, r: &TickRecord) {
        let mut columns = self.columns.iter_mut();
        self.layout.values(r, |x| {
            if let Some(column) = columns.next() {
                column.push(x.unwrap_or(f64::NAN));
            }
        });
    }

    /// The log as a dict of 1-D float64 arrays.
    pub fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let dict = PyDict::new(py);
        for (name, column) in self.names.iter().zip(&self.columns) {
            dict.set_item(name, array1(py, column))?;
        }
        Ok(dict)
    }
}

/// Runs `setup` once; the summary as JSON (the entries of `summary.json`'s `runs`) and the log.
pub fn run_experiment(
    setup: ExperimentSetup,
    optimal: bool,
) -> (Result<serde_json::Value, String>, Log) {
    let ticks = (setup.duration / setup.params.period).round() as usize;
    let mut log = Log::new(
        setup.slave.dof(),
        &setup.params.task_axes,
        setup.obstacles.len(),
        ticks,
    );
    let mut camera = match setup.obstacle_camera() {
        Ok(camera) => camera,
        Err(e) => return (Err(format!("the scenario's [camera] section: {e}")), log),
    };
    let experiment = Experiment::new(setup);
    let result = experiment.run(
        optimal,
        camera.as_mut(),
        &mut |r| {
            log.row(r);
            Ok(())
        },
        &mut |_| {},
    );
    let summary = result
        .map_err(|e| e.to_string())
        .and_then(|s| serde_json::to_value(&s).map_err(|e| e.to_string()));
    (summary, log)
}
