//! The per-tick log's columns, the one definition that `log.csv` (the `telesync run` command)
//! and the Python package's `telesync.run` log share.
//!
//! For n joints, m task axes and k obstacles the columns are, in order: `t`; `q1..qn`,
//! `v1..vn`; `target_*`, `tool_*`, `error_*` on the task axes (`_x`, `_y`, `_z`); `tau1..taun`,
//! `tau_o1..tau_on`; per obstacle j `obstacleJ_measured_x`, `_measured_y` (the held camera
//! measurement nearest the true centre, empty where the camera holds none), `obstacleJ_true_x`,
//! `_true_y`; `clearance1..clearancen`; `objective`.

use crate::TickRecord;

const AXES: [&str; 3] = ["x", "y", "z"];

/// The columns of a log for a slave with `joints` joints, the task axes `task_axes` (indices
/// into x, y, z) and `obstacles` obstacles.
#[derive(Debug, Clone, PartialEq)]
pub struct LogColumns {
    joints: usize,
    task_axes: Vec<usize>,
    obstacles: usize,
}

impl LogColumns {
    pub fn new(joints: usize, task_axes: &[usize], obstacles: usize) -> Self {
        Self {
            joints,
            task_axes: task_axes.to_vec(),
            obstacles,
        }
    }

    /// The column names, in order.
    pub fn names(&self) -> Vec<String> {
        let mut names = vec!["t".to_string()];
        let joints = |names: &mut Vec<String>, prefix: &str| {
            names.extend((1..=self.joints).map(|i| format!("{prefix}{i}")));
        };
        joints(&mut names, "q");
        joints(&mut names, "v");
        for prefix in ["target", "tool", "error"] {
            names.extend(
                self.task_axes
                    .iter()
                    .map(|&a| format!("{prefix}_{}", AXES[a])),
            );
        }
        joints(&mut names, "tau");
        joints(&mut names, "tau_o");
        for k in 1..=self.obstacles {
            for part in ["measured_x", "measured_y", "true_x", "true_y"] {
                names.push(format!("obstacle{k}_{part}"));
            }
        }
        joints(&mut names, "clearance");
        names.push("objective".into());
        names
    }

    /// Hands `cell` the values of one tick in column order: None for an empty cell (no held
    /// measurement, or fewer true obstacles than columns). Measured obstacles are matched to
    /// the true ones by proximity. Allocates nothing.
    pub fn values(&self, r: &TickRecord, mut cell: impl FnMut(Option<f64>)) {
        cell(Some(r.t));
        for list in [r.q, r.v, r.target, r.tool, r.error, r.tau, r.tau_o] {
            list.iter().for_each(|x| cell(Some(*x)));
        }
        for k in 0..self.obstacles {
            let truth = r.truth.get(k).map(|(p, _)| *p);
            let measured = truth.and_then(|p| {
                r.measured
                    .iter()
                    .min_by(|a, c| (a.position - p).norm().total_cmp(&(c.position - p).norm()))
            });
            for value in [
                measured.map(|m| m.position.x),
                measured.map(|m| m.position.y),
                truth.map(|p| p.x),
                truth.map(|p| p.y),
            ] {
                cell(value);
            }
        }
        r.clearance.iter().for_each(|x| cell(Some(*x)));
        cell(Some(r.objective));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use telesync_core::control::ObstacleObservation;

    #[test]
    fn every_value_lands_in_its_named_column() {
        let columns = LogColumns::new(3, &[0, 1], 2);
        let names = columns.names();
        assert_eq!(names.len(), 2 + 5 * 3 + 3 * 2 + 4 * 2);
        let (q, v, e) = ([0.1, 0.2, 0.3], [1.0, 2.0, 3.0], [1e-3, -2e-3]);
        let truth = [
            (Vector3::new(-0.3, -0.28, 0.0), 0.02),
            (Vector3::new(0.5, 0.5, 0.0), 0.02),
        ];
        // Two measurements: the second is the nearer to the first true obstacle, the first to
        // the second.
        let measured = [
            ObstacleObservation {
                position: Vector3::new(0.4, 0.4, 0.0),
                radius: 0.02,
                stamp: 0.0,
            },
            ObstacleObservation {
                position: Vector3::new(-0.31, -0.27, 0.0),
                radius: 0.02,
                stamp: 0.0,
            },
        ];
        let record = TickRecord {
            t: 0.5,
            q: &q,
            v: &v,
            target: &[0.2, -0.3],
            tool: &[0.25, -0.35],
            error: &e,
            tau: &[4.0, 5.0, 6.0],
            tau_o: &[0.4, 0.5, 0.6],
            measured: &measured,
            truth: &truth,
            clearance: &[0.01, 0.02, 0.03],
            objective: 7.5,
        };
        let mut values = Vec::new();
        columns.values(&record, |x| values.push(x));
        assert_eq!(values.len(), names.len());
        let at = |name: &str| at_in(&names, &values, name);
        assert_eq!(at("t"), Some(0.5));
        assert_eq!(at("q3"), Some(0.3));
        assert_eq!(at("v1"), Some(1.0));
        assert_eq!(at("target_y"), Some(-0.3));
        assert_eq!(at("tool_x"), Some(0.25));
        assert_eq!(at("error_y"), Some(-2e-3));
        assert_eq!(at("tau2"), Some(5.0));
        assert_eq!(at("tau_o3"), Some(0.6));
        assert_eq!(at("obstacle1_measured_x"), Some(-0.31));
        assert_eq!(at("obstacle1_true_y"), Some(-0.28));
        assert_eq!(at("obstacle2_measured_y"), Some(0.4));
        assert_eq!(at("obstacle2_true_x"), Some(0.5));
        assert_eq!(at("clearance3"), Some(0.03));
        assert_eq!(at("objective"), Some(7.5));
        // Nothing held: the measured cells are empty, the true ones not.
        let mut values = Vec::new();
        columns.values(
            &TickRecord {
                measured: &[],
                ..record
            },
            |x| values.push(x),
        );
        assert_eq!(at_in(&names, &values, "obstacle1_measured_x"), None);
        assert_eq!(at_in(&names, &values, "obstacle1_true_x"), Some(-0.3));
    }

    fn at_in(names: &[String], values: &[Option<f64>], name: &str) -> Option<f64> {
        values[names.iter().position(|n| n == name).unwrap()]
    }
}
