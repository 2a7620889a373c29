//! The whole experiment from Python: one run of a scenario, its summary as JSON and its per-tick
//! log as columns (the columns of `log.csv`).

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use telesync_sim::scenario::{CameraSection, ExperimentSetup};
use telesync_sim::{Experiment, TickRecord};
use telesync_vision::{CameraConfig, CameraMode, Threshold};

use crate::convert::array1;

/// The camera modes a scenario names.
const CAMERAS: [&str; 2] = ["vision", "true_position"];

/// Refuses an unknown camera mode.
pub fn check_camera(mode: &str) -> PyResult<()> {
    if CAMERAS.contains(&mode) {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "camera {mode:?}: expected \"vision\" or \"true_position\""
        )))
    }
}

/// The scenario's `[camera]` section as the vision crate's typed settings (as `telesync run`
/// converts it).
fn camera_config(camera: &CameraSection) -> CameraConfig {
    CameraConfig {
        mode: if camera.mode == "vision" {
            CameraMode::Vision
        } else {
            CameraMode::TruePosition
        },
        rate_hz: camera.rate_hz,
        latency_s: camera.latency_s,
        noise_m: camera.noise_m,
        width_px: camera.width_px,
        height_px: camera.height_px,
        view_center_m: camera.view_center_m,
        pixels_per_m: camera.pixels_per_m,
        pixel_noise: camera.pixel_noise,
        blur_px: camera.blur_px,
        threshold: u8::try_from(camera.threshold).map_or(Threshold::Otsu, Threshold::Fixed),
        min_area_px: camera.min_area_px,
        seed: camera.seed,
    }
}

/// The per-tick log as named columns.
pub struct Log {
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

const AXES: [&str; 3] = ["x", "y", "z"];

impl Log {
    /// The columns of `log.csv` for n joints, the task axes and k obstacles, `ticks` rows.
    fn new(n: usize, task_axes: &[usize], obstacles: usize, ticks: usize) -> Self {
        let mut names = vec!["t".to_string()];
        let joints = |names: &mut Vec<String>, prefix: &str| {
            names.extend((1..=n).map(|i| format!("{prefix}{i}")));
        };
        joints(&mut names, "q");
        joints(&mut names, "v");
        for prefix in ["target", "tool", "error"] {
            names.extend(task_axes.iter().map(|&a| format!("{prefix}_{}", AXES[a])));
        }
        joints(&mut names, "tau");
        joints(&mut names, "tau_o");
        for k in 1..=obstacles {
            for part in ["measured_x", "measured_y", "true_x", "true_y"] {
                names.push(format!("obstacle{k}_{part}"));
            }
        }
        joints(&mut names, "clearance");
        names.push("objective".into());
        let columns = vec![Vec::with_capacity(ticks); names.len()];
        Self { names, columns }
    }

    /// Appends one tick: the measured obstacle nearest each true one (NaN where the camera
    /// holds none), as `log.csv` matches them.
    fn row(&mut self, r: &TickRecord) {
        let mut values = vec![r.t];
        for list in [r.q, r.v, r.target, r.tool, r.error, r.tau, r.tau_o] {
            values.extend_from_slice(list);
        }
        for (p, _) in r.truth {
            let measured = r
                .measured
                .iter()
                .min_by(|a, b| (a.position - p).norm().total_cmp(&(b.position - p).norm()));
            match measured {
                Some(m) => values.extend([m.position.x, m.position.y]),
                None => values.extend([f64::NAN, f64::NAN]),
            }
            values.extend([p.x, p.y]);
        }
        values.extend_from_slice(r.clearance);
        values.push(r.objective);
        for (column, value) in self.columns.iter_mut().zip(values) {
            column.push(value);
        }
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
    let mut camera = match camera_config(&setup.camera).build() {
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
