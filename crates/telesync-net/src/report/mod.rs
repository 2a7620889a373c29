//! The results of an on-line run, from the robot's and the controller's per-tick logs: the
//! run's `log.csv`, `summary.json` with the keys `telesync run` writes, and `timing.json`.
//!
//! [`write_results`] is its stages: read the logs (`columns`), join them tick by tick into
//! log.csv and the summary's samples (`join`), draw the figures, then write timing.json
//! (`timing`) and summary.json last (`summary_json`), each through a `.partial` name.
//!
//! Clearances are against the true obstacle positions and the plant's true joints, as
//! `telesync run` computes them, so the two runs compare directly.

mod columns;
mod join;
mod summary_json;
mod table;
mod timing;

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use telesync_sim::methods::Method;
use telesync_sim::scenario::ExperimentSetup;
use telesync_sim::RunSummary;

use columns::Logs;
pub use table::Table;
pub use timing::{Percentiles, Timing};

/// What a run wrote.
pub struct RunResults {
    pub summary: RunSummary,
    pub timing: Timing,
    pub written: Vec<PathBuf>,
    /// Why the results do not describe the run asked for (summary.json's `incomplete`); empty
    /// for a complete run.
    pub problems: Vec<String>,
}

/// What the supervisor of a run knows about how it went, beyond the nodes' logs.
#[derive(Debug, Clone, Default)]
pub struct RunStatus {
    /// Stopped (Ctrl-C) before its end.
    pub interrupted: bool,
    /// Why the run did not do what it was asked (a brake on a late torque without a fault, a
    /// controller step that failed).
    pub problems: Vec<String>,
}

/// Writes `text` to `path` through a temporary name, so a failure leaves no complete-looking
/// file.
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let partial = path.with_extension("partial");
    std::fs::write(&partial, text)
        .with_context(|| format!("cannot write {}", partial.display()))?;
    std::fs::rename(&partial, path).with_context(|| format!("cannot write {}", path.display()))
}

/// Which run of `telesync run` an on-line run is: the scenario's method, or its τ_O = 0
/// comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunKind {
    /// The scenario's method: keyed `optimal` in summary.json whatever the method, as
    /// `telesync run` keys its main run.
    Main(Method),
    /// The PID-only comparison (`--pid-only`): keyed `pid_only`.
    PidOnly,
}

impl RunKind {
    /// The run's key in summary.json's `runs` and `paper_outcomes`.
    pub fn key(self) -> &'static str {
        match self {
            RunKind::Main(_) => "optimal",
            RunKind::PidOnly => "pid_only",
        }
    }

    /// The method the controller ran.
    pub fn method(self) -> Method {
        match self {
            RunKind::Main(m) => m,
            RunKind::PidOnly => Method::PidOnly,
        }
    }
}

/// How a run was asked for and what it took, beyond its logs.
#[derive(Debug, Clone, Copy)]
pub struct RunInfo<'a> {
    pub kind: RunKind,
    /// Draw the figures.
    pub figures: bool,
    /// The camera's name in the summary (`vision` or `true_position`).
    pub camera: &'a str,
    /// Control ticks planned.
    pub ticks: u64,
    /// Wall-clock length of the run (s).
    pub wall_s: f64,
}

/// Joins `robot.csv` and `controller.csv` in `dir` into log.csv, summary.json and timing.json.
/// `run.figures` draws the figures (after log.csv, before summary.json, which is written last).
/// summary.json has `telesync run`'s keys: `completed`, `interrupted`, and the paper's outcomes
/// only for a complete run, else `incomplete` (why not).
pub fn write_results(
    setup: &ExperimentSetup,
    dir: &Path,
    run: &RunInfo,
    online: serde_json::Value,
    status: RunStatus,
) -> Result<RunResults> {
    let logs = Logs::read(dir)?;
    let joined = join::join(setup, dir, run, &logs, status.interrupted)?;
    let mut written = vec![joined.log_path];
    if run.figures {
        written.extend(crate::figures::draw(setup, dir, &joined.series.finish())?);
    }
    let h = setup.params.period;
    let summary = joined.summary.finish(
        run.kind.method().has_optimal_term(),
        run.camera,
        run.ticks as f64 * h,
        &setup.params.joint_limit,
        run.wall_s,
    );
    let timing = Timing::of(&logs, run.ticks, h, joined.held_older);
    let (doc, problems) = summary_json::document(setup, run.kind, &summary, online, status)?;
    let summary_path = dir.join("summary.json");
    let timing_path = dir.join("timing.json");
    write_atomic(
        &timing_path,
        &(serde_json::to_string_pretty(&timing)? + "\n"),
    )?;
    write_atomic(&summary_path, &(serde_json::to_string_pretty(&doc)? + "\n"))?;
    Ok(RunResults {
        summary,
        timing,
        written: written
            .into_iter()
            .chain([timing_path, summary_path])
            .collect(),
        problems,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use telesync_sim::methods;

    /// The `optimal` flag of each method is what `telesync run` records for it: the built
    /// controller runs the paper's optimal term (paper, closest_point) or it does not.
    #[test]
    fn the_optimal_flag_is_the_methods() {
        let setup = crate::params::OnlineScenario::load(None).unwrap().setup;
        for method in Method::available_all() {
            let c = methods::build(
                method,
                setup.slave.clone(),
                &setup.params,
                &setup.safety_params(),
            )
            .unwrap();
            let runs_optimal_term =
                c.params().optimal_term && matches!(c.name(), "paper" | "closest_point");
            assert_eq!(
                RunKind::Main(method).method().has_optimal_term(),
                runs_optimal_term,
                "{method}"
            );
            assert_eq!(RunKind::Main(method).key(), "optimal");
        }
        assert!(!RunKind::PidOnly.method().has_optimal_term());
        assert_eq!(RunKind::PidOnly.key(), "pid_only");
    }
}
