//! From URDF text to a robot model.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use telesync_core::{Inertial, Joint, JointKind, JointLimits, ModelError, RobotModel};
use urdf_rs::JointType;

use crate::source::Source;
use crate::{transmission, UrdfError};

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

/// Loads the chain described by `options` from a URDF file.
pub fn load_file(path: impl AsRef<Path>, options: &LoadOptions) -> Result<RobotModel, UrdfError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|source| UrdfError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    load_str(&text, path, options)
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        // URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
        UnitQuaternion::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]),
    )
}

/// Loads the chain from URDF text; `file` names it in errors.
pub fn load_str(text: &str, file: &Path, options: &LoadOptions) -> Result<RobotModel, UrdfError> {
    let file_buf: PathBuf = file.to_path_buf();
    let doc = roxmltree::Document::parse(text).map_err(|e| {
        let pos = e.pos();
        UrdfError::Xml {
            file: file_buf.clone(),
            line: pos.row,
            column: pos.col,
            message: e.to_string(),
        }
    })?;
    let source = Source { doc };
    if !source.doc.root_element().has_tag_name("robot") {
        return Err(UrdfError::Element {
            file: file_buf,
            line: source.line(source.doc.root_element()),
            element: source.doc.root_element().tag_name().name().to_string(),
            message: "expected the root element <robot>".into(),
        });
    }
    let robot = urdf_rs::read_from_string(text).map_err(|e| UrdfError::Urdf {
        file: file_buf.clone(),
        message: e.to_string(),
    })?;
    let actuators = transmission::read(&source).map_err(|(line, message)| UrdfError::Chain {
        file: file_buf.clone(),
        line,
        message,
    })?;

    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    let missing = |link: &str, role| UrdfError::MissingLink {
        file: file_buf.clone(),
        link: link.to_string(),
        role,
        available: robot
            .links
            .iter()
            .map(|l| l.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
    };
    if !links.contains_key(options.tool.as_str()) {
        return Err(missing(&options.tool, "tool"));
    }
    if let Some(base) = &options.base {
        if !links.contains_key(base.as_str()) {
            return Err(missing(base, "base"));
        }
    }
    // Each link has at most one parent joint in a tree.
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    for joint in &robot.joints {
        for (role, link) in [("parent", &joint.parent.link), ("child", &joint.child.link)] {
            if !links.contains_key(link.as_str()) {
                return Err(UrdfError::Chain {
                    file: file_buf.clone(),
                    line: source.line_of("joint", &joint.name, &[role]),
                    message: format!(
                        "joint `{}` names {role} link `{link}`, which does not exist",
                        joint.name
                    ),
                });
            }
        }
        if let Some(previous) = parent_joint.insert(joint.child.link.as_str(), joint) {
            return Err(UrdfError::Chain {
                file: file_buf.clone(),
                line: source.line_of("joint", &joint.name, &[]),
                message: format!(
                    "link `{}` is the child of both `{}` and `{}`: the links must form a tree",
                    joint.child.link, previous.name, joint.name
                ),
            });
        }
    }
    // Walk from the tool up to the base.
    let mut path: Vec<&urdf_rs::Joint> = Vec::new();
    let mut link = options.tool.as_str();
    loop {
        if options.base.as_deref() == Some(link) {
            break;
        }
        match parent_joint.get(link) {
            Some(joint) => {
                if path.len() > robot.joints.len() {
                    return Err(UrdfError::Chain {
                        file: file_buf.clone(),
                        line: source.line_of("joint", &joint.name, &[]),
                        message: "the joints form a loop".into(),
                    });
                }
                path.push(joint);
                link = joint.parent.link.as_str();
            }
            None if options.base.is_none() => break,
            None => {
                return Err(UrdfError::Chain {
                    file: file_buf.clone(),
                    line: source.line_of("link", link, &[]),
                    message: format!(
                        "no chain from base `{}` to tool `{}`: going up from the tool ends at `{link}`, on another branch",
                        options.base.as_deref().unwrap_or(""),
                        options.tool
                    ),
                });
            }
        }
    }
    path.reverse();
    let base_name = options.base.clone().unwrap_or_else(|| link.to_string());

    let inertial_of = |link_name: &str| -> Result<Inertial, UrdfError> {
        if !source.has_child("link", link_name, "inertial") {
            return Ok(Inertial::massless());
        }
        let inertial = &links[link_name].inertial;
        let model_error = |path: &[&str], e: ModelError| UrdfError::Model {
            file: file_buf.clone(),
            line: source.line_of("link", link_name, path),
            source: e,
        };
        let mass = inertial.mass.value;
        if !(mass.is_finite() && mass > 0.0) {
            return Err(model_error(
                &["inertial", "mass"],
                ModelError::NonPositiveMass {
                    body: format!("link `{link_name}`"),
                    mass,
                },
            ));
        }
        let i = &inertial.inertia;
        let tensor = Matrix3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        );
        let body = Inertial {
            mass,
            com: Vector3::zeros(),
            inertia: tensor,
        };
        body.validate(&format!("link `{link_name}`"))
            .map_err(|e| model_error(&["inertial", "inertia"], e))?;
        Ok(body.expressed_in(&pose(&inertial.origin)))
    };

    // Fold fixed joints: `pending` is the pose of the current frame in the last moving body.
    let mut joints: Vec<Joint> = Vec::new();
    let mut pending = Isometry3::identity();
    for urdf_joint in &path {
        let child = urdf_joint.child.link.as_str();
        let origin = pending * pose(&urdf_joint.origin);
        let line = source.line_of("joint", &urdf_joint.name, &[]);
        let kind = match urdf_joint.joint_type {
            JointType::Fixed => {
                pending = origin;
                if let Some(body) = joints.last_mut() {
                    let merged = body
                        .body
                        .merged(&inertial_of(child)?.expressed_in(&pending));
                    body.body = merged;
                }
                continue;
            }
            JointType::Revolute => JointKind::Revolute { continuous: false },
            JointType::Continuous => JointKind::Revolute { continuous: true },
            JointType::Prismatic => JointKind::Prismatic,
            ref other => {
                return Err(UrdfError::Element {
                    file: file_buf.clone(),
                    line,
                    element: "joint".into(),
                    message: format!(
                        "joint `{}` has type {other:?}; telesync's serial chains take revolute, continuous, prismatic and fixed joints",
                        urdf_joint.name
                    ),
                });
            }
        };
        let model_error = |e: ModelError| UrdfError::Model {
            file: file_buf.clone(),
            line,
            source: e,
        };
        let axis = Vector3::from(urdf_joint.axis.xyz.0);
        let mut joint = Joint::new(&urdf_joint.name, kind, origin, axis, inertial_of(child)?)
            .map_err(model_error)?;
        let limit = &urdf_joint.limit;
        let positive_or_inf = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
        let has_limit = source.has_child("joint", &urdf_joint.name, "limit");
        let (lower, upper) = match kind {
            JointKind::Revolute { continuous: true } => (f64::NEG_INFINITY, f64::INFINITY),
            _ if has_limit => (limit.lower, limit.upper),
            _ => (f64::NEG_INFINITY, f64::INFINITY),
        };
        let (effort, velocity) = if has_limit {
            (
                positive_or_inf(limit.effort),
                positive_or_inf(limit.velocity),
            )
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        joint = joint
            .with_limits(JointLimits {
                lower,
                upper,
                effort,
                velocity,
            })
            .map_err(|e| UrdfError::Model {
                file: file_buf.clone(),
                line: source.line_of("joint", &urdf_joint.name, &["limit"]),
                source: e,
            })?;
        if let Some(dynamics) = &urdf_joint.dynamics {
            joint = joint
                .with_damping(dynamics.damping)
                .map_err(|e| UrdfError::Model {
                    file: file_buf.clone(),
                    line: source.line_of("joint", &urdf_joint.name, &["dynamics"]),
                    source: e,
                })?;
        }
        if let Some(actuator) = actuators.get(&urdf_joint.name) {
            joint = joint
                .with_armature(actuator.armature())
                .map_err(|e| UrdfError::Model {
                    file: file_buf.clone(),
                    line: actuator.line,
                    source: e,
                })?;
        }
        joints.push(joint);
        pending = Isometry3::identity();
    }
    RobotModel::new(
        robot.name.clone(),
        base_name,
        options.tool.clone(),
        joints,
        pending,
        options.gravity,
    )
    .map_err(|e| UrdfError::Model {
        file: file_buf.clone(),
        line: 1,
        source: e,
    })
}
