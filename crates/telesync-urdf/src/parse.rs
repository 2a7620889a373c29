//! From URDF text to a [`Urdf`]: each element read once, each number checked where it stands.

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use roxmltree::Node;

use crate::description::{Ignored, JointType, Limit, Link, LinkInertial, Urdf, UrdfJoint};
use crate::source::{child, elements, Source, MAX_BYTES};
use crate::{transmission, UrdfError, Warning};

const XYZ: &str = "3 finite numbers separated by spaces (m)";
const RPY: &str = "3 finite numbers separated by spaces (roll, pitch, yaw in rad)";
const NAME: &str = "a name";

fn any(_: f64) -> bool {
    true
}

fn non_negative(x: f64) -> bool {
    x >= 0.0
}

impl Urdf {
    /// Reads and parses a URDF file (at most [`MAX_BYTES`]).
    pub fn read_file(path: impl AsRef<Path>) -> Result<Self, UrdfError> {
        let path = path.as_ref();
        let io = |source| UrdfError::Io {
            file: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::open(path).map_err(io)?;
        let size = file.metadata().map_err(io)?.len();
        let mut bytes = Vec::new();
        file.take(MAX_BYTES + 1)
            .read_to_end(&mut bytes)
            .map_err(io)?;
        if bytes.len() as u64 > MAX_BYTES {
            return Err(UrdfError::TooLarge {
                file: path.to_path_buf(),
                bytes: size.max(bytes.len() as u64),
                limit: MAX_BYTES,
            });
        }
        let text = String::from_utf8(bytes)
            .map_err(|e| io(std::io::Error::new(std::io::ErrorKind::InvalidData, e)))?;
        Self::parse(&text, path)
    }

    /// Parses URDF text; `file` names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<Self, UrdfError> {
        let source = Source::parse(text, file)?;
        let robot = source.doc.root_element();
        if !robot.has_tag_name("robot") {
            return Err(source.error(robot, "expected the root element <robot>"));
        }
        let mut urdf = Urdf {
            file: file.to_path_buf(),
            name: robot.attribute("name").unwrap_or("").to_string(),
            links: Vec::new(),
            joints: Vec::new(),
            ignored: Vec::new(),
            warnings: Vec::new(),
            actuators: HashMap::new(),
            link_index: HashMap::new(),
            parent_joint: HashMap::new(),
        };
        let mut joint_lines: HashMap<String, u32> = HashMap::new();
        for node in elements(robot) {
            match node.tag_name().name() {
                "link" => {
                    let link = read_link(&source, node, &mut urdf)?;
                    if let Some(&first) = urdf.link_index.get(&link.name) {
                        return Err(duplicate(&source, "link", &link, urdf.links[first].line));
                    }
                    urdf.link_index.insert(link.name.clone(), urdf.links.len());
                    urdf.links.push(link);
                }
                "joint" => {
                    let joint = read_joint(&source, node, &mut urdf)?;
                    if let Some(&first) = joint_lines.get(&joint.name) {
                        return Err(UrdfError::Duplicate {
                            file: file.to_path_buf(),
                            line: joint.line,
                            first_line: first,
                            kind: "joint",
                            name: joint.name,
                        });
                    }
                    joint_lines.insert(joint.name.clone(), joint.line);
                    urdf.joints.push(joint);
                }
                "transmission" => match transmission::read(&source, node)? {
                    Some((joint, actuator)) => {
                        urdf.actuators.insert(joint, actuator);
                    }
                    None => urdf.ignore(
                        &source,
                        node,
                        "a transmission without Drake's rotor inertia or gear ratio",
                    ),
                },
                "material" => urdf.ignore(&source, node, "appearance"),
                "gazebo" => urdf.ignore(&source, node, "simulator settings"),
                _ => urdf.ignore(&source, node, "not part of a URDF's kinematics or dynamics"),
            }
        }
        urdf.connect(&source)?;
        Ok(urdf)
    }

    fn ignore(&mut self, source: &Source, node: Node, reason: &'static str) {
        self.ignored.push(Ignored {
            element: node.tag_name().name().to_string(),
            line: source.line(node),
            reason,
        });
    }

    fn warn(&mut self, line: u32, subject: &str, message: String) {
        self.warnings.push(Warning {
            file: self.file.clone(),
            line,
            subject: Some(subject.to_string()),
            message,
        });
    }

    /// Checks that every joint names existing links and that the links form a forest, and
    /// indexes each link's parent joint.
    fn connect(&mut self, source: &Source) -> Result<(), UrdfError> {
        let file = || source.file.to_path_buf();
        for (index, joint) in self.joints.iter().enumerate() {
            for (role, link) in [("parent", &joint.parent), ("child", &joint.child)] {
                if !self.link_index.contains_key(link) {
                    return Err(UrdfError::Chain {
                        file: file(),
                        line: joint.line,
                        message: format!(
                            "joint `{}` names {role} link `{link}`, which does not exist",
                            joint.name
                        ),
                    });
                }
            }
            if let Some(previous) = self.parent_joint.insert(joint.child.clone(), index) {
                return Err(UrdfError::Chain {
                    file: file(),
                    line: joint.line,
                    message: format!(
                        "link `{}` is the child of both `{}` (line {}) and `{}`: the links must form a tree",
                        joint.child, self.joints[previous].name, self.joints[previous].line, joint.name
                    ),
                });
            }
        }
        // Walk up from every link, marking links whose way up is known to end at a root, so
        // that the whole check is linear in the number of links.
        let mut reaches_root = vec![false; self.links.len()];
        let mut on_walk = vec![usize::MAX; self.links.len()];
        let mut walk = Vec::new();
        for start in 0..self.links.len() {
            let mut link = start;
            walk.clear();
            while !reaches_root[link] {
                if on_walk[link] == start {
                    let joint = &self.joints[self.parent_joint[&self.links[link].name]];
                    return Err(UrdfError::Chain {
                        file: file(),
                        line: joint.line,
                        message: format!(
                            "joint `{}` closes a loop: the links must form a tree",
                            joint.name
                        ),
                    });
                }
                on_walk[link] = start;
                walk.push(link);
                match self.parent_joint.get(&self.links[link].name) {
                    Some(&j) => link = self.link_index[&self.joints[j].parent],
                    None => break,
                }
            }
            for &l in &walk {
                reaches_root[l] = true;
            }
        }
        Ok(())
    }
}

fn duplicate(source: &Source, kind: &'static str, link: &Link, first_line: u32) -> UrdfError {
    UrdfError::Duplicate {
        file: source.file.to_path_buf(),
        line: link.line,
        first_line,
        kind,
        name: link.name.clone(),
    }
}

/// `<origin xyz rpy>` of `node`, identity if absent.
fn origin(source: &Source, node: Node) -> Result<Isometry3<f64>, UrdfError> {
    let Some(origin) = child(node, "origin") else {
        return Ok(Isometry3::identity());
    };
    let xyz = source.numbers(origin, "xyz", Some([0.0; 3]), any, XYZ)?;
    let rpy = source.numbers(origin, "rpy", Some([0.0; 3]), any, RPY)?;
    Ok(Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        // URDF rpy: fixed-axis roll about x, then pitch about y, then yaw about z.
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    ))
}

fn read_link(source: &Source, node: Node, urdf: &mut Urdf) -> Result<Link, UrdfError> {
    let name = source.required(node, "name", NAME)?.to_string();
    let mut inertial = None;
    for part in elements(node) {
        match part.tag_name().name() {
            "inertial" => inertial = read_inertial(source, part, &name, urdf)?,
            "visual" | "collision" => urdf.ignore(source, part, "geometry and appearance"),
            _ => urdf.ignore(source, part, "not part of a URDF link"),
        }
    }
    Ok(Link {
        name,
        line: source.line(node),
        inertial,
    })
}

/// `<inertial>`: `None` when the mass is 0 (a frame). Numbers must be finite; their physics
/// (mass ≥ 0, a consistent tensor) is checked when a chain uses the link.
fn read_inertial(
    source: &Source,
    node: Node,
    link: &str,
    urdf: &mut Urdf,
) -> Result<Option<LinkInertial>, UrdfError> {
    let Some(mass_node) = child(node, "mass") else {
        return Err(source.error(
            node,
            format!("link `{link}`: expected a <mass value=\"…\"/> (kg)"),
        ));
    };
    let [mass] = source.numbers(mass_node, "value", None, any, "a finite number ≥ 0 (kg)")?;
    let tensor_node = child(node, "inertia");
    let mut tensor = Matrix3::zeros();
    if let Some(t) = tensor_node {
        const MOMENT: &str = "a finite number (kg·m²)";
        let value = |name| source.numbers::<1>(t, name, None, any, MOMENT).map(|[v]| v);
        let (ixx, ixy, ixz) = (value("ixx")?, value("ixy")?, value("ixz")?);
        let (iyy, iyz, izz) = (value("iyy")?, value("iyz")?, value("izz")?);
        tensor = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
    }
    let origin = origin(source, node)?;
    if mass == 0.0 {
        if tensor != Matrix3::zeros() {
            let line = tensor_node.map_or(source.line(node), |t| source.line(t));
            urdf.warn(
                line,
                link,
                format!("link `{link}` has mass 0 kg: loaded as a frame, its inertia tensor dropped (rotational inertia needs mass)"),
            );
        }
        return Ok(None);
    }
    let Some(tensor_node) = tensor_node else {
        return Err(source.error(node, format!("link `{link}` has mass {mass} kg: expected an <inertia ixx=… ixy=… ixz=… iyy=… iyz=… izz=…/> (kg·m², all zero for a point mass)")));
    };
    Ok(Some(LinkInertial {
        origin,
        mass,
        mass_line: source.line(mass_node),
        inertia: tensor,
        inertia_line: source.line(tensor_node),
    }))
}

fn joint_type(source: &Source, node: Node) -> Result<JointType, UrdfError> {
    const TYPES: &str = "revolute, continuous, prismatic, fixed, floating or planar";
    let text = source.required(node, "type", TYPES)?;
    Ok(match text {
        "revolute" => JointType::Revolute,
        "continuous" => JointType::Continuous,
        "prismatic" => JointType::Prismatic,
        "fixed" => JointType::Fixed,
        "floating" => JointType::Floating,
        "planar" => JointType::Planar,
        _ => {
            return Err(UrdfError::BadAttribute {
                file: source.file.to_path_buf(),
                line: source.line(node),
                element: "joint".into(),
                attribute: "type".into(),
                value: text.to_string(),
                expected: TYPES,
            })
        }
    })
}

fn read_joint(source: &Source, node: Node, urdf: &mut Urdf) -> Result<UrdfJoint, UrdfError> {
    let name = source.required(node, "name", NAME)?.to_string();
    let kind = joint_type(source, node)?;
    let link_of = |role: &str| -> Result<String, UrdfError> {
        let Some(element) = child(node, role) else {
            return Err(source.error(
                node,
                format!("joint `{name}`: expected a <{role} link=\"…\"/>"),
            ));
        };
        Ok(source
            .required(element, "link", "the name of a link")?
            .to_string())
    };
    let (parent, child_link) = (link_of("parent")?, link_of("child")?);
    let line = source.line(node);
    let mut joint = UrdfJoint {
        name,
        line,
        kind,
        parent,
        child: child_link,
        origin: origin(source, node)?,
        axis: Vector3::x(),
        axis_line: line,
        limit: None,
        damping: 0.0,
        friction: 0.0,
        dynamics_line: line,
        mimic: None,
    };
    for part in elements(node) {
        match part.tag_name().name() {
            "origin" | "parent" | "child" => {}
            "axis" => {
                const AXIS: &str = "3 finite numbers separated by spaces, not all zero";
                joint.axis =
                    Vector3::from(source.numbers(part, "xyz", Some([1.0, 0.0, 0.0]), any, AXIS)?);
                joint.axis_line = source.line(part);
            }
            "limit" => joint.limit = Some(read_limit(source, part)?),
            "dynamics" => {
                const FRICTION: &str = "a finite number ≥ 0 (N·m·s/rad or N·s/m)";
                let number = |a| {
                    source
                        .number(part, a, non_negative, FRICTION)
                        .map(|v| v.unwrap_or(0.0))
                };
                joint.damping = number("damping")?;
                joint.friction = number("friction")?;
                joint.dynamics_line = source.line(part);
            }
            "mimic" => {
                let of = source.required(part, "joint", "the name of the joint mimicked")?;
                source.number(part, "multiplier", any, "a finite number")?;
                source.number(part, "offset", any, "a finite number (rad or m)")?;
                joint.mimic = Some((of.to_string(), source.line(part)));
            }
            "calibration" => urdf.ignore(source, part, "homing references; telesync has no homing"),
            "safety_controller" => urdf.ignore(
                source,
                part,
                "a controller's soft limits; telesync keeps to <limit>",
            ),
            _ => urdf.ignore(source, part, "not part of a URDF joint"),
        }
    }
    if joint.friction > 0.0 && kind.moves() {
        urdf.warn(
            joint.dynamics_line,
            &joint.name,
            format!(
                "joint `{}`: Coulomb friction {} is not modelled (only the viscous damping is)",
                joint.name, joint.friction
            ),
        );
    }
    if let Some(limit) = joint.limit {
        if matches!(kind, JointType::Revolute | JointType::Prismatic)
            && (limit.lower.is_none() || limit.upper.is_none())
        {
            urdf.warn(
                limit.line,
                &joint.name,
                format!(
                    "joint `{}`: <limit> without lower or upper: URDF's default 0 is used, range [{}, {}]",
                    joint.name,
                    limit.lower.unwrap_or(0.0),
                    limit.upper.unwrap_or(0.0)
                ),
            );
        }
    }
    Ok(joint)
}

fn read_limit(source: &Source, node: Node) -> Result<Limit, UrdfError> {
    const POSITION: &str = "a finite number (rad or m)";
    const RATE: &str = "a finite number ≥ 0 (0 for none)";
    Ok(Limit {
        line: source.line(node),
        lower: source.number(node, "lower", any, POSITION)?,
        upper: source.number(node, "upper", any, POSITION)?,
        effort: source.number(node, "effort", non_negative, RATE)?,
        velocity: source.number(node, "velocity", non_negative, RATE)?,
    })
}
