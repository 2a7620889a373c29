//! From a parsed URDF to the robot model of one chain.

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Vector3};
use telesync_core::verify;
use telesync_core::{Inertial, Joint, JointKind, JointLimits, ModelError, RobotModel};

use crate::description::{JointType, Link, Urdf, UrdfJoint};
use crate::{UrdfError, Warning};

/// Which chain to take from the URDF, and under which gravity.
#[derive(Debug, Clone)]
pub struct LoadOptions {
    /// The base link (world frame W); the root of the tool's tree if `None`.
    pub base: Option<String>,
    /// The tool link (frame E).
    pub tool: String,
    /// Gravitational acceleration in W (m/s²); URDF's usual convention is (0, 0, −9.81).
    pub gravity: Vector3<f64>,
}

impl LoadOptions {
    /// The chain from the root to `tool` under gravity (0, 0, −9.81).
    pub fn tool(tool: impl Into<String>) -> Self {
        Self {
            base: None,
            tool: tool.into(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
        }
    }
}

/// A chain's model, with the warnings about its links and joints.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub model: RobotModel,
    /// Warnings about the file as a whole and about the links and joints of this chain.
    pub warnings: Vec<Warning>,
    file: PathBuf,
    /// Line of each moving joint of `model`.
    joint_lines: Vec<u32>,
}

impl Loaded {
    /// Whether forward dynamics is defined for the chain ([`verify::check_dynamics`]), the
    /// error naming the joint and its line.
    pub fn check_dynamics(&self) -> Result<(), UrdfError> {
        verify::check_dynamics(&self.model).map_err(|source| {
            let joint = match &source {
                ModelError::JointMovesNoInertia { joint }
                | ModelError::JointsMoveSameInertia { joint, .. } => Some(joint),
                _ => None,
            };
            let line = joint
                .and_then(|name| self.model.joints.iter().position(|j| &j.name == name))
                .map_or(1, |i| self.joint_lines[i]);
            UrdfError::Model {
                file: self.file.clone(),
                line,
                source,
            }
        })
    }
}

/// Loads the chain described by `options` from a URDF file, for forward dynamics: a chain in
/// which some joint moves no inertia is refused ([`Loaded::check_dynamics`]).
pub fn load_file(path: impl AsRef<Path>, options: &LoadOptions) -> Result<RobotModel, UrdfError> {
    let loaded = Urdf::read_file(path)?.chain(options)?;
    loaded.check_dynamics()?;
    Ok(loaded.model)
}

/// [`load_file`] from URDF text; `file` names it in errors.
pub fn load_str(text: &str, file: &Path, options: &LoadOptions) -> Result<RobotModel, UrdfError> {
    let loaded = Urdf::parse(text, file)?.chain(options)?;
    loaded.check_dynamics()?;
    Ok(loaded.model)
}

impl Urdf {
    /// The model of the chain `options` names: fixed joints folded into the bodies and frames
    /// around them, links off the chain ignored. Kinematics and the mass matrix are defined;
    /// [`Loaded::check_dynamics`] says whether forward dynamics is.
    pub fn chain(&self, options: &LoadOptions) -> Result<Loaded, UrdfError> {
        let (path, base) = self.path(&options.tool, options.base.as_deref())?;
        let model_error = |line, source| UrdfError::Model {
            file: self.file.clone(),
            line,
            source,
        };
        let mut joints: Vec<Joint> = Vec::new();
        let mut joint_lines = Vec::new();
        // Pose of the current frame in the last moving body (the base before the first joint).
        let mut pending = Isometry3::identity();
        for urdf_joint in &path {
            let origin = pending * urdf_joint.origin;
            let child = self.link(&urdf_joint.child).ok_or_else(|| {
                self.joint_error(urdf_joint, format!("no link `{}`", urdf_joint.child))
            })?;
            let body = self.body(child)?;
            let kind = match urdf_joint.kind {
                JointType::Fixed => {
                    pending = origin;
                    // Bodies welded to the base do not move; others join the last moving body.
                    if let Some(last) = joints.last_mut() {
                        last.body = last.body.merged(&body.expressed_in(&pending));
                    }
                    continue;
                }
                JointType::Revolute => JointKind::Revolute { continuous: false },
                JointType::Continuous => JointKind::Revolute { continuous: true },
                JointType::Prismatic => JointKind::Prismatic,
                JointType::Floating | JointType::Planar => {
                    return Err(self.joint_error(urdf_joint, format!(
                        "joint `{}` has type {}; telesync's serial chains take revolute, continuous, prismatic and fixed joints",
                        urdf_joint.name, urdf_joint.kind.name()
                    )));
                }
            };
            if let Some((of, line)) = &urdf_joint.mimic {
                return Err(UrdfError::Chain {
                    file: self.file.clone(),
                    line: *line,
                    message: format!(
                        "joint `{}` mimics `{of}`: coupled (mimic) joints are not supported on a chain; end the chain before it or make it fixed",
                        urdf_joint.name
                    ),
                });
            }
            let joint = Joint::new(&urdf_joint.name, kind, origin, urdf_joint.axis, body)
                .map_err(|e| model_error(urdf_joint.axis_line, e))?;
            joints.push(self.configure(joint, urdf_joint)?);
            joint_lines.push(urdf_joint.line);
            pending = Isometry3::identity();
        }
        let tool_line = self.link(&options.tool).map_or(1, |l| l.line);
        let model = RobotModel::new(
            self.name.clone(),
            base,
            options.tool.clone(),
            joints,
            pending,
            options.gravity,
        )
        .map_err(|e| model_error(tool_line, e))?;
        let on_chain = |subject: &str| {
            subject == model.base || path.iter().any(|j| j.name == subject || j.child == subject)
        };
        let warnings = self
            .warnings
            .iter()
            .filter(|w| w.subject.as_deref().is_none_or(on_chain))
            .cloned()
            .collect();
        Ok(Loaded {
            model,
            warnings,
            file: self.file.clone(),
            joint_lines,
        })
    }

    fn joint_error(&self, joint: &UrdfJoint, message: String) -> UrdfError {
        UrdfError::Element {
            file: self.file.clone(),
            line: joint.line,
            element: "joint".into(),
            message,
        }
    }

    /// A link's mass properties in its own frame, checked: massless links are frames.
    fn body(&self, link: &Link) -> Result<Inertial, UrdfError> {
        let Some(inertial) = &link.inertial else {
            return Ok(Inertial::massless());
        };
        let body = Inertial {
            mass: inertial.mass,
            com: Vector3::zeros(),
            inertia: inertial.inertia,
        };
        body.validate(&format!("link `{}`", link.name))
            .map_err(|source| {
                let line = match source {
                    ModelError::NonPositiveMass { .. } => inertial.mass_line,
                    _ => inertial.inertia_line,
                };
                UrdfError::Model {
                    file: self.file.clone(),
                    line,
                    source,
                }
            })?;
        Ok(body.expressed_in(&inertial.origin))
    }

    /// Limits (infinite where the URDF has none), damping and rotor inertia of a moving joint.
    fn configure(&self, joint: Joint, urdf_joint: &UrdfJoint) -> Result<Joint, UrdfError> {
        let error = |line, source| UrdfError::Model {
            file: self.file.clone(),
            line,
            source,
        };
        let mut limits = JointLimits::default();
        if let Some(limit) = &urdf_joint.limit {
            // URDF: effort and velocity 0 mean no limit; lower and upper default to 0.
            let none_if_zero = |x: Option<f64>| match x {
                Some(x) if x > 0.0 => x,
                _ => f64::INFINITY,
            };
            limits.effort = none_if_zero(limit.effort);
            limits.velocity = none_if_zero(limit.velocity);
            if urdf_joint.kind != JointType::Continuous {
                limits.lower = limit.lower.unwrap_or(0.0);
                limits.upper = limit.upper.unwrap_or(0.0);
            }
        }
        let line_of_limit = urdf_joint.limit.map_or(urdf_joint.line, |l| l.line);
        let mut joint = joint
            .with_limits(limits)
            .map_err(|e| error(line_of_limit, e))?
            .with_damping(urdf_joint.damping)
            .map_err(|e| error(urdf_joint.dynamics_line, e))?;
        if let Some(actuator) = self.actuators.get(&urdf_joint.name) {
            joint = joint
                .with_armature(actuator.armature())
                .map_err(|e| error(actuator.line, e))?;
        }
        Ok(joint)
    }
}
