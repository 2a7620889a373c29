//! Scenarios: every parameter of a run, read from TOML.
//!
//! Unknown keys and values of the wrong type are errors from the TOML reader, with their line;
//! values out of range are checked here and reported at the line of their key.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use serde::Deserialize;
use telesync_core::control::{ControllerParams, ObstacleDistance, SensitivityScheme};
use telesync_core::{Kinematics, PantographMaster, RobotModel};
use telesync_urdf::LoadOptions;
use thiserror::Error;

use crate::font::HersheyFont;
use crate::methods::Method;
use crate::obstacle_path::ScriptedObstacle;
use crate::operator::{layout, Operator};

/// The paper's experiment, embedded.
pub const PAPER_SCENARIO: &str = include_str!("../scenarios/paper.toml");
/// The paper's slave URDF, embedded for `builtin:slave_planar3`.
pub const SLAVE_PLANAR3_URDF: &str = include_str!("../../../models/slave_planar3.urdf");
/// The 7-DOF arm URDF, embedded for `builtin:arm7`.
pub const ARM7_URDF: &str = include_str!("../../../models/arm7.urdf");

/// A scenario that cannot run, with the file and line where known.
#[derive(Debug, Error)]
#[error("{}{}: {message}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct ScenarioError {
    pub file: PathBuf,
    pub line: Option<usize>,
    pub message: String,
}

/// One value for every joint, or one per joint.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum PerJoint {
    One(f64),
    List(Vec<f64>),
}

impl PerJoint {
    fn expand(&self, n: usize) -> Result<Vec<f64>, String> {
        match self {
            PerJoint::One(x) => Ok(vec![*x; n]),
            PerJoint::List(v) if v.len() == 1 => Ok(vec![v[0]; n]),
            PerJoint::List(v) if v.len() == n => Ok(v.clone()),
            PerJoint::List(v) => Err(format!(
                "has {} values; give 1 or one per joint ({n})",
                v.len()
            )),
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlaveSection {
    pub urdf: String,
    pub base_link: Option<String>,
    pub tool_link: String,
    pub gravity: [f64; 3],
    pub initial_q: Vec<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MasterSection {
    pub l2_m: f64,
    pub l3_m: f64,
    pub initial_q: [f64; 3],
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSection {
    pub period_s: f64,
    pub task_axes: Vec<usize>,
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
    pub ki: Vec<f64>,
    pub gamma: PerJoint,
    pub alpha: PerJoint,
    pub rho: PerJoint,
    pub mu: PerJoint,
    pub joint_limit_rad: PerJoint,
    /// Centres of the joint ranges (rad); 0 (symmetric limits) if absent.
    #[serde(default)]
    pub joint_center_rad: Option<PerJoint>,
    pub barrier_margin_rad: f64,
    pub master_scale: f64,
    pub master_offset_m: Vec<f64>,
    pub master_velocity_filter_s: f64,
    pub obstacle_distance: String,
    pub link_radius_m: f64,
    pub sensitivity_limit: f64,
    /// Add the model's gravity torque to τ (not in the paper).
    #[serde(default)]
    pub gravity_compensation: bool,
    /// "implicit_trapezoid" or "implicit_explicit".
    pub sensitivity_scheme: String,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatorSection {
    pub text: String,
    pub x_height_m: f64,
    /// Width of the whole text (m); the letters are scaled horizontally to it. Natural
    /// proportions if absent.
    #[serde(default)]
    pub width_m: Option<f64>,
    pub origin_m: [f64; 2],
    pub hold_s: f64,
    pub approach_s: f64,
    pub write_end_s: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSection {
    pub radius_m: f64,
    pub path: Vec<[f64; 3]>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    pub substeps: usize,
    /// The plant's model against the controller's: factors on each body's mass (and inertia),
    /// its centre-of-mass offset, the joints' viscous friction and rotor inertia. 1 if absent.
    #[serde(default)]
    pub mass_scale: Option<PerJoint>,
    #[serde(default)]
    pub com_scale: Option<PerJoint>,
    #[serde(default)]
    pub friction_scale: Option<PerJoint>,
    #[serde(default)]
    pub rotor_inertia_scale: Option<PerJoint>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EncoderSection {
    pub counts_per_rev: u32,
    pub noise_rad: f64,
    pub seed: u64,
}

/// The camera's settings; `mode` picks the true-position camera or the vision pipeline.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSection {
    pub mode: String,
    pub rate_hz: f64,
    pub latency_s: f64,
    pub noise_m: f64,
    pub width_px: u32,
    pub height_px: u32,
    pub view_center_m: [f64; 2],
    pub pixels_per_m: f64,
    pub pixel_noise: f64,
    pub blur_px: f64,
    pub threshold: i32,
    pub min_area_px: u32,
    pub seed: u64,
}

/// A scenario as written in TOML.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    /// The avoidance method: "paper" (default with `obstacle_distance = "link_end"`),
    /// "closest_point", "pid_only", "potential_field" or "cbf" (see [`crate::methods`]).
    #[serde(default)]
    pub method: Option<Method>,
    pub duration_s: f64,
    pub compare_pid_only: bool,
    pub transient_s: f64,
    pub slave: SlaveSection,
    pub master: MasterSection,
    pub controller: ControllerSection,
    pub operator: OperatorSection,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSection>,
    pub plant: PlantSection,
    pub encoders: EncoderSection,
    pub camera: CameraSection,
    /// Where the scenario came from (for errors and relative URDF paths); not in the TOML.
    #[serde(skip)]
    pub source: PathBuf,
    #[serde(skip)]
    text: String,
}

/// Everything a run needs, built from a scenario.
#[derive(Debug, Clone)]
pub struct ExperimentSetup {
    pub name: String,
    pub duration: f64,
    pub transient: f64,
    pub compare_pid_only: bool,
    pub slave: RobotModel,
    /// The simulated slave: the controller's model with the scenario's model errors.
    pub plant_model: RobotModel,
    /// The avoidance method of the main run.
    pub method: Method,
    pub slave_q0: Vec<f64>,
    pub master: PantographMaster,
    pub operator: Operator,
    pub params: ControllerParams,
    pub obstacles: Vec<ScriptedObstacle>,
    pub substeps: usize,
    pub encoders: EncoderSection,
    pub camera: CameraSection,
}

/// The 1-based line of `key` in `[section]` (the `index`-th `[[section]]` for arrays of tables),
/// or of a top-level key when `section` is empty.
fn line_of(text: &str, section: &str, index: usize, key: &str) -> Option<usize> {
    let mut in_section = section.is_empty();
    let mut seen = 0;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.starts_with('[') {
            let name = line.trim_matches(|c| c == '[' || c == ']').trim();
            in_section = name == section && {
                seen += 1;
                seen == index + 1
            };
            continue;
        }
        if in_section {
            if key.is_empty() {
                return Some(i);
            }
            if let Some(rest) = line.strip_prefix(key) {
                if rest.trim_start().starts_with('=') {
                    return Some(i + 1);
                }
            }
        }
    }
    None
}

impl Scenario {
    /// Parses a scenario; `source` names it in errors.
    pub fn parse(text: &str, source: &Path) -> Result<Self, ScenarioError> {
        let mut scenario: Scenario = toml::from_str(text).map_err(|e| {
            let line = e
                .span()
                .map(|span| text[..span.start].matches('\n').count() + 1);
            ScenarioError {
                file: source.to_path_buf(),
                line,
                message: e.message().trim().to_string(),
            }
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
            message: format!("cannot read the scenario: {e}"),
        })?;
        Self::parse(&text, path)
    }

    fn error(
        &self,
        section: &str,
        index: usize,
        key: &str,
        message: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError {
            file: self.source.clone(),
            line: line_of(&self.text, section, index, key),
            message: format!(
                "{}{key}: {}",
                if section.is_empty() {
                    String::new()
                } else {
                    format!("[{section}] ")
                },
                message.into()
            ),
        }
    }

    fn load_slave(&self) -> Result<RobotModel, ScenarioError> {
        let s = &self.slave;
        let options = LoadOptions {
            base: s.base_link.clone(),
            tool: s.tool_link.clone(),
            gravity: Vector3::from(s.gravity),
        };
        let result = match s.urdf.as_str() {
            "builtin:slave_planar3" => telesync_urdf::load_str(
                SLAVE_PLANAR3_URDF,
                Path::new("builtin:slave_planar3"),
                &options,
            ),
            "builtin:arm7" => {
                telesync_urdf::load_str(ARM7_URDF, Path::new("builtin:arm7"), &options)
            }
            path => {
                let base = self.source.parent().unwrap_or(Path::new("."));
                telesync_urdf::load_file(base.join(path), &options)
            }
        };
        result.map_err(|e| self.error("slave", 0, "urdf", e.to_string()))
    }

    /// The controller's model `slave` with the `[plant]` section's model errors.
    fn plant_model(&self, slave: &RobotModel) -> Result<RobotModel, ScenarioError> {
        let n = slave.dof();
        let p = &self.plant;
        let factors = |key: &str, v: &Option<PerJoint>| -> Result<Vec<f64>, ScenarioError> {
            let values = match v {
                Some(v) => v.expand(n).map_err(|m| self.error("plant", 0, key, m))?,
                None => vec![1.0; n],
            };
            if values
                .iter()
                .any(|x| !(x.is_finite() && *x > 0.0 && *x <= 10.0))
            {
                return Err(self.error(
                    "plant",
                    0,
                    key,
                    format!("{values:?}: factors must be in (0, 10]"),
                ));
            }
            Ok(values)
        };
        let mass = factors("mass_scale", &p.mass_scale)?;
        let com = factors("com_scale", &p.com_scale)?;
        let friction = factors("friction_scale", &p.friction_scale)?;
        let rotor = factors("rotor_inertia_scale", &p.rotor_inertia_scale)?;
        let mut model = slave.clone();
        for (i, joint) in model.joints.iter_mut().enumerate() {
            joint.body.mass *= mass[i];
            joint.body.inertia *= mass[i];
            joint.body.com *= com[i];
            joint.damping *= friction[i];
            joint.armature *= rotor[i];
        }
        Ok(model)
    }

    /// Checks every value and builds the models, the operator, the obstacles and the controller
    /// parameters. Fails with the file and line of the first bad value.
    pub fn build(&self) -> Result<ExperimentSetup, ScenarioError> {
        let positive = |section: &str, key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(self.error(section, 0, key, format!("{v} must be a positive number")))
            }
        };
        positive("", "duration_s", self.duration_s)?;
        if !(self.transient_s >= 0.0 && self.transient_s < self.duration_s) {
            return Err(self.error("", 0, "transient_s", "must be ≥ 0 and shorter than the run"));
        }
        let slave = self.load_slave()?;
        let n = slave.dof();
        if self.slave.initial_q.len() != n || self.slave.initial_q.iter().any(|x| !x.is_finite()) {
            return Err(self.error(
                "slave",
                0,
                "initial_q",
                format!(
                    "expected {n} finite joint positions, got {:?}",
                    self.slave.initial_q
                ),
            ));
        }
        let master = PantographMaster {
            l2: self.master.l2_m,
            l3: self.master.l3_m,
        };
        positive("master", "l2_m", master.l2)?;
        positive("master", "l3_m", master.l3)?;

        let c = &self.controller;
        let per_joint =
            |key: &str, v: &PerJoint| v.expand(n).map_err(|m| self.error("controller", 0, key, m));
        let params = ControllerParams {
            task_axes: c.task_axes.clone(),
            kp: c.kp.clone(),
            kd: c.kd.clone(),
            ki: c.ki.clone(),
            gamma: per_joint("gamma", &c.gamma)?,
            alpha: per_joint("alpha", &c.alpha)?,
            rho: per_joint("rho", &c.rho)?,
            mu: per_joint("mu", &c.mu)?,
            joint_limit: per_joint("joint_limit_rad", &c.joint_limit_rad)?,
            joint_center: match &c.joint_center_rad {
                Some(v) => per_joint("joint_center_rad", v)?,
                None => vec![0.0; n],
            },
            barrier_margin: c.barrier_margin_rad,
            period: c.period_s,
            master_scale: c.master_scale,
            master_offset: c.master_offset_m.clone(),
            master_velocity_filter: c.master_velocity_filter_s,
            obstacle_distance: match c.obstacle_distance.as_str() {
                "link_end" => ObstacleDistance::LinkEnd,
                "closest_point" => ObstacleDistance::ClosestPoint,
                other => {
                    return Err(self.error(
                        "controller",
                        0,
                        "obstacle_distance",
                        format!("{other:?}: expected \"link_end\" or \"closest_point\""),
                    ))
                }
            },
            link_radius: c.link_radius_m,
            sensitivity_limit: c.sensitivity_limit,
            optimal_term: true,
            gravity_compensation: c.gravity_compensation,
            sensitivity_scheme: match c.sensitivity_scheme.as_str() {
                "implicit_trapezoid" => SensitivityScheme::ImplicitTrapezoid,
                "implicit_explicit" => SensitivityScheme::ImplicitExplicit,
                other => {
                    return Err(self.error(
                        "controller",
                        0,
                        "sensitivity_scheme",
                        format!(
                            "{other:?}: expected \"implicit_trapezoid\" or \"implicit_explicit\""
                        ),
                    ))
                }
            },
        };
        params.validate(n).map_err(|e| {
            let key = match e.name {
                "joint_limit" => "joint_limit_rad",
                "joint_center" => "joint_center_rad",
                "master_offset" => "master_offset_m",
                "period" => "period_s",
                "barrier_margin" => "barrier_margin_rad",
                "master_velocity_filter" => "master_velocity_filter_s",
                "link_radius" => "link_radius_m",
                other => other,
            };
            self.error("controller", 0, key, e.message)
        })?;

        // The operator and the text.
        let o = &self.operator;
        positive("operator", "x_height_m", o.x_height_m)?;
        positive("operator", "approach_s", o.approach_s)?;
        if let Some(w) = o.width_m {
            positive("operator", "width_m", w)?;
        }
        if !(o.hold_s >= 0.0
            && o.hold_s + o.approach_s < o.write_end_s
            && o.write_end_s <= self.duration_s)
        {
            return Err(self.error(
                "operator",
                0,
                "write_end_s",
                "the times must satisfy 0 ≤ hold_s, hold_s + approach_s < write_end_s ≤ duration_s",
            ));
        }
        let font = HersheyFont::script_simplex();
        let path = layout(&font, &o.text, o.x_height_m, o.width_m, o.origin_m)
            .map_err(|m| self.error("operator", 0, "text", m))?;
        let start = master.tool_position(&self.master.initial_q);
        let operator = Operator {
            master,
            start: [start.x, start.y],
            path,
            hold: o.hold_s,
            approach: o.approach_s,
            write_end: o.write_end_s,
        };
        // Every target must be reachable by the master and inside the slave's reach.
        let reach: f64 = {
            let mut r = 0.0;
            let mut previous = Vector3::zeros();
            let mut data = telesync_core::RobotData::<f64>::new(&slave);
            telesync_core::kinematics::forward_kinematics(&slave, &mut data, &vec![0.0; n]);
            for i in 0..n {
                r += (data.link_end[i] - previous).norm();
                previous = data.link_end[i];
            }
            r
        };
        let map = telesync_core::control::MasterMap::from_params(&params);
        let dt = 0.01;
        let mut t = 0.0;
        while t <= self.duration_s {
            let p = operator.position(t);
            let Some(q) = master.inverse_planar(p[0], p[1]) else {
                return Err(self.error("operator", 0, "origin_m", format!("the text leaves the master's workspace at t = {t:.2} s (master point {:.3}, {:.3} m)", p[0], p[1])));
            };
            let target = map.target_from_joints(&master, &q);
            let target_norm = target[..map.dim].iter().map(|x| x * x).sum::<f64>().sqrt();
            if target_norm > 0.98 * reach {
                return Err(self.error("operator", 0, "origin_m", format!("unreachable target at t = {t:.2} s: {:.3} m from the slave's base, its reach is {reach:.3} m", target_norm)));
            }
            t += dt;
        }

        // Obstacles.
        let mut obstacles = Vec::new();
        for (k, ob) in self.obstacles.iter().enumerate() {
            if !(ob.radius_m.is_finite() && ob.radius_m > 0.0) {
                return Err(self.error("obstacles", k, "radius_m", "must be a positive number"));
            }
            if ob.path.is_empty() || ob.path.iter().any(|w| w.iter().any(|x| !x.is_finite())) {
                return Err(self.error(
                    "obstacles",
                    k,
                    "path",
                    "needs at least one finite waypoint [t, x, y]",
                ));
            }
            if ob.path.windows(2).any(|w| w[1][0] <= w[0][0]) {
                return Err(self.error(
                    "obstacles",
                    k,
                    "path",
                    "waypoint times must increase strictly",
                ));
            }
            let scripted = ScriptedObstacle {
                radius: ob.radius_m,
                waypoints: ob
                    .path
                    .iter()
                    .map(|w| (w[0], Vector3::new(w[1], w[2], 0.0)))
                    .collect(),
            };
            let (closest, when) =
                scripted.closest_approach(&Vector3::zeros(), self.duration_s, 0.01);
            if closest < ob.radius_m + params.link_radius {
                return Err(self.error("obstacles", k, "path", format!(
                    "the obstacle passes over the slave's base at t = {when:.2} s ({:.3} m from it): no arm configuration can avoid it",
                    closest
                )));
            }
            obstacles.push(scripted);
        }
        positive("plant", "substeps", self.plant.substeps as f64)?;
        let plant_model = self.plant_model(&slave)?;
        let method = match self.method {
            Some(m) if !m.available() => {
                return Err(self.error(
                    "",
                    0,
                    "method",
                    format!("{m} is not in this build: rebuild telesync with `--features cbf`"),
                ))
            }
            Some(m) => m,
            None => match params.obstacle_distance {
                ObstacleDistance::LinkEnd => Method::Paper,
                ObstacleDistance::ClosestPoint => Method::ClosestPoint,
            },
        };
        let cam = &self.camera;
        if cam.mode != "vision" && cam.mode != "true_position" {
            return Err(self.error(
                "camera",
                0,
                "mode",
                format!("{:?}: expected \"vision\" or \"true_position\"", cam.mode),
            ));
        }
        positive("camera", "rate_hz", cam.rate_hz)?;
        positive("camera", "pixels_per_m", cam.pixels_per_m)?;
        if !(cam.latency_s >= 0.0
            && cam.noise_m >= 0.0
            && cam.pixel_noise >= 0.0
            && cam.blur_px >= 0.0)
        {
            return Err(self.error("camera", 0, "latency_s", "latency and noise must be ≥ 0"));
        }
        if cam.threshold > 255 || cam.threshold < -1 {
            return Err(self.error("camera", 0, "threshold", "expected 0-255, or -1 for Otsu's"));
        }
        if !(self.encoders.noise_rad >= 0.0) {
            return Err(self.error("encoders", 0, "noise_rad", "must be ≥ 0"));
        }
        Ok(ExperimentSetup {
            name: self.name.clone(),
            duration: self.duration_s,
            transient: self.transient_s,
            compare_pid_only: self.compare_pid_only,
            slave,
            plant_model,
            method,
            slave_q0: self.slave.initial_q.clone(),
            master,
            operator,
            params,
            obstacles,
            substeps: self.plant.substeps,
            encoders: self.encoders.clone(),
            camera: self.camera.clone(),
        })
    }
}
