//! The on-line parameters (watchdog thresholds, the rejoin speed), read from the scenario's
//! optional `[online]` table, and the scenario itself through telesync-sim's public API.
//!
//! The `[online]` table is taken out of the text before telesync-sim parses the rest (its lines
//! are blanked, so that telesync-sim's errors still name the right line).

use std::path::Path;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use telesync_sim::scenario::ExperimentSetup;
use telesync_sim::Scenario;

/// Watchdog thresholds (s) and the rejoin speed. The defaults are what robot integrators expect:
/// UR's RTDE halts on a 20 ms receive timeout, MoveIt Servo on a 0.1 s command timeout.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct OnlineParams {
    /// Master readings older than this: the target is held, its velocity zero (s).
    pub master_hold_s: f64,
    /// Master readings older than this: protective stop (s).
    pub master_stop_s: f64,
    /// Obstacle observations older than this: the last position is kept, the event logged (s).
    pub obstacle_stale_s: f64,
    /// Obstacle observations older than this: protective stop until the camera returns (s).
    pub obstacle_stop_s: f64,
    /// Torque commands older than this at the robot: brake and latch until `resume` (s).
    pub command_timeout_s: f64,
    /// Speed at which the target joins the master's again after a hold or a stop (m/s).
    pub rejoin_speed_m_s: f64,
}

impl Default for OnlineParams {
    fn default() -> Self {
        Self {
            master_hold_s: 0.02,
            master_stop_s: 0.1,
            obstacle_stale_s: 0.5,
            obstacle_stop_s: 1.5,
            command_timeout_s: 0.01,
            rejoin_speed_m_s: 0.05,
        }
    }
}

impl OnlineParams {
    /// Checks that every threshold is positive and finite and that each stop comes after its
    /// hold.
    pub fn validate(&self) -> Result<()> {
        let all = [
            ("master_hold_s", self.master_hold_s),
            ("master_stop_s", self.master_stop_s),
            ("obstacle_stale_s", self.obstacle_stale_s),
            ("obstacle_stop_s", self.obstacle_stop_s),
            ("command_timeout_s", self.command_timeout_s),
            ("rejoin_speed_m_s", self.rejoin_speed_m_s),
        ];
        for (name, v) in all {
            if !(v.is_finite() && v > 0.0) {
                bail!("[online] {name} = {v}: must be a positive number");
            }
        }
        if self.master_stop_s < self.master_hold_s {
            bail!("[online] master_stop_s must be ≥ master_hold_s");
        }
        if self.obstacle_stop_s < self.obstacle_stale_s {
            bail!("[online] obstacle_stop_s must be ≥ obstacle_stale_s");
        }
        Ok(())
    }
}

/// A scenario with its on-line parameters.
pub struct OnlineScenario {
    pub setup: ExperimentSetup,
    pub online: OnlineParams,
    /// The scenario's text (to hand to child processes).
    pub text: String,
}

/// Blanks the `[online]` table's lines; returns (rest, the table's text).
fn split_online(text: &str) -> (String, String) {
    let mut rest = String::with_capacity(text.len());
    let mut online = String::new();
    let mut inside = false;
    for line in text.lines() {
        let trimmed = line.trim();
        if trimmed.starts_with('[') {
            inside = trimmed.trim_start_matches('[').trim_end_matches(']').trim() == "online";
        }
        if inside {
            if !trimmed.starts_with('[') {
                online.push_str(line);
                online.push('\n');
            }
            rest.push('\n');
        } else {
            rest.push_str(line);
            rest.push('\n');
        }
    }
    (rest, online)
}

impl OnlineScenario {
    /// Parses `text`; `source` names it in errors and anchors relative URDF paths.
    pub fn parse(text: &str, source: &Path) -> Result<Self> {
        let (rest, online) = split_online(text);
        let online: OnlineParams = toml::from_str(&online)
            .map_err(|e| anyhow::anyhow!("{} [online]: {}", source.display(), e.message()))?;
        online
            .validate()
            .with_context(|| source.display().to_string())?;
        let setup = Scenario::parse(&rest, source)?.build()?;
        Ok(Self {
            setup,
            online,
            text: text.to_string(),
        })
    }

    /// The scenario in `path`, or the embedded paper experiment.
    pub fn load(path: Option<&Path>) -> Result<Self> {
        match path {
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("cannot read the scenario {}", p.display()))?;
                Self::parse(&text, p)
            }
            None => Self::parse(
                telesync_sim::scenario::PAPER_SCENARIO,
                Path::new("<embedded paper scenario>"),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_online_table_is_read_and_the_rest_keeps_its_lines() {
        let text = "a = 1\n[online]\nmaster_hold_s = 0.03\n\n[b]\nc = 2\n";
        let (rest, online) = split_online(text);
        assert_eq!(rest.lines().count(), text.lines().count());
        assert_eq!(rest.lines().nth(5), Some("c = 2"));
        let p: OnlineParams = toml::from_str(&online).unwrap();
        assert_eq!(p.master_hold_s, 0.03);
        assert_eq!(p.master_stop_s, OnlineParams::default().master_stop_s);
    }

    #[test]
    fn a_stop_before_its_hold_is_refused() {
        let p = OnlineParams {
            master_stop_s: 0.01,
            ..Default::default()
        };
        assert!(p.validate().is_err());
    }
}
