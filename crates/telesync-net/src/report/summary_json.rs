//! summary.json, with the keys `telesync run` writes: `scenario`, `completed`, `interrupted`,
//! `runs` (the run's summary under its [`RunKind::key`]), `online` (what teleop saw), and
//! either `paper_outcomes` (the paper's claims about the run, for a complete run only) or
//! `incomplete` (why the run does not describe the one asked for).

use serde_json::json;
use telesync_sim::scenario::ExperimentSetup;
use telesync_sim::RunSummary;

use super::{RunKind, RunStatus};

/// summary.json's document for a run of `kind` summarised in `summary`, and the problems that
/// make it incomplete (none for a complete run).
pub(super) fn document(
    setup: &ExperimentSetup,
    kind: RunKind,
    summary: &RunSummary,
    online: serde_json::Value,
    status: RunStatus,
) -> serde_json::Result<(serde_json::Value, Vec<String>)> {
    let mut runs = serde_json::Map::new();
    runs.insert(kind.key().into(), serde_json::to_value(summary)?);
    let label = match kind {
        RunKind::Main(_) => "on-line",
        RunKind::PidOnly => "on-line τ_O = 0",
    };
    let mut problems: Vec<String> = incomplete(label, summary).into_iter().collect();
    problems.extend(status.problems);
    let completed = problems.is_empty();
    let mut doc = json!({
        "scenario": setup.name,
        "completed": completed,
        "interrupted": status.interrupted,
        "runs": runs,
        "online": online,
    });
    if completed {
        doc["paper_outcomes"] = paper_outcomes(kind, summary);
    } else {
        doc["incomplete"] = json!(problems);
    }
    Ok((doc, problems))
}

/// Why `s` does not describe the whole run asked for, as `telesync run` words it.
fn incomplete(label: &str, s: &RunSummary) -> Option<String> {
    if s.interrupted {
        return Some(format!(
            "the {label} run was interrupted after {} of {} ticks",
            s.ticks, s.ticks_planned
        ));
    }
    (!s.completed).then(|| {
        format!(
            "the {label} run did not complete: the robot ran {} of {} ticks",
            s.ticks, s.ticks_planned
        )
    })
}

/// The paper's claims about one run, under the keys `telesync run` writes for it.
fn paper_outcomes(kind: RunKind, s: &RunSummary) -> serde_json::Value {
    let key = kind.key();
    let mut outcomes = serde_json::Map::new();
    outcomes.insert(
        format!("{key}_error_below_10mm"),
        json!(s.max_error_m_after_transient < 0.01),
    );
    match kind {
        RunKind::Main(_) => outcomes.insert(format!("{key}_no_collision"), json!(!s.collided)),
        RunKind::PidOnly => outcomes.insert(
            format!("{key}_link2_collides"),
            json!(s.collision_links.contains(&2)),
        ),
    };
    outcomes.insert(
        format!("{key}_joint_limits_respected"),
        json!(s.joint_limits_respected),
    );
    serde_json::Value::Object(outcomes)
}
