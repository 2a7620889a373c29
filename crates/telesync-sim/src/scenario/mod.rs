//! Scenarios: every parameter of a run, read from TOML, checked, and built into a run.
//!
//! - [`schema`]: what the file may say (serde types; a scenario writes back as TOML).
//! - [`bounds`]: what a run may ask for (duration, ticks, substeps, period), the bounds named in
//!   the errors.
//! - [`build`](Scenario::build): checks every value and the run's feasibility (every target
//!   reachable, the start inside the joint limits and clear of the obstacles) and makes the
//!   [`ExperimentSetup`].
//!
//! Every error names the file, the line of the key (from the TOML reader's spans), the key, and
//! what was expected.

pub mod bounds;
mod build;
mod error;
pub mod schema;
mod setup;
mod source_map;

use std::path::Path;

pub use error::{Problem, ScenarioError};
pub use schema::{
    CameraSection, ControllerSection, EncoderSection, MasterSection, Method, ObstacleSection,
    OperatorSection, PerJoint, PlantSection, Scenario, SlaveSection, CAMERA_MODES,
};
pub use setup::ExperimentSetup;
pub use source_map::{Segment, SourceMap};

/// The paper's experiment, embedded: the source of the default run.
pub const PAPER_SCENARIO: &str = include_str!("../../scenarios/paper.toml");
/// The paper's slave URDF, embedded for `builtin:slave_planar3`.
pub const SLAVE_PLANAR3_URDF: &str = include_str!("../../../../models/slave_planar3.urdf");
/// The 7-DOF arm URDF, embedded for `builtin:arm7`.
pub const ARM7_URDF: &str = include_str!("../../../../models/arm7.urdf");

impl Scenario {
    /// Parses a scenario; `source` names it in errors.
    pub fn parse(text: &str, source: &Path) -> Result<Self, ScenarioError> {
        let mut scenario: Scenario = toml::from_str(text).map_err(|e| ScenarioError {
            file: source.to_path_buf(),
            line: e.span().map(|span| SourceMap::line_at(text, span.start)),
            key: String::new(),
            problem: Problem::Syntax(e.message().trim().to_string()),
        })?;
        scenario.source = source.to_path_buf();
        scenario.text = text.to_string();
        Ok(scenario)
    }

    /// The embedded paper experiment.
    pub fn paper() -> Self {
        Self::parse(PAPER_SCENARIO, Path::new("<embedded paper scenario>"))
            .expect("the embedded scenario parses")
    }

    /// Reads a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: path.to_path_buf(),
            line: None,
            key: String::new(),
            problem: Problem::Invalid(format!("cannot read the scenario: {e}")),
        })?;
        Self::parse(&text, path)
    }

    /// The scenario as TOML (comments are not kept).
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        toml::to_string(self)
    }
}
