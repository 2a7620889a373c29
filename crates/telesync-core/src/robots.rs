//! The robots telesync builds in code: the paper's slave and chains of n equal links, all hanging
//! in the vertical plane, and a small spatial chain for checks of the general algorithms
//! ([`spatial_chain`]).
//!
//! Geometry (y up, the arm hanging at q = 0): joint axes along −z, links hanging along −y at
//! q = 0, gravity (0, −9.81, 0). With link lengths lᵢ the tool is at
//! x = −Σ lᵢ sin(q₁+…+qᵢ), y = −Σ lᵢ cos(q₁+…+qᵢ).
//! Each link is a square aluminium rod of side [`LINK_THICKNESS`] with its centre of mass at
//! mid-link: m l²/12 about the joint axis z and about x, m w²/6 about its own axis y.
//! Such chains are planar, so the model runs them on the planar kernel
//! ([`crate::RobotModel::is_planar`]).

use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use crate::{Inertial, Joint, JointKind, JointLimits, ModelError, RobotModel};

/// Parameters of one link of a chain in the vertical plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainLink {
    /// Length (m).
    pub length: f64,
    /// Mass (kg), centre of mass at mid-link.
    pub mass: f64,
    /// Viscous friction of the joint driving it (N·m·s/rad).
    pub damping: f64,
    /// Reflected rotor inertia of that joint (kg·m²).
    pub armature: f64,
}

/// Side of the square cross-section of the paper's aluminium links (m).
pub const LINK_THICKNESS: f64 = 0.009525;

/// Joint limit of the paper's slave, q* = 5π/6 (rad).
pub const PAPER_JOINT_LIMIT: f64 = 2.618;

/// The paper's slave, with telesync's assumed parameters: l = (0.20, 0.15, 0.102) m, m = (0.60, 0.40, 0.20) kg,
/// B = 0.05 N·m·s/rad, rotor inertia 3.8e-7 kg·m² × 66.9² on each joint, limits ±2.618 rad,
/// effort limits 10 N·m.
pub fn paper_slave() -> RobotModel {
    let rotor = 3.8e-7 * 66.9 * 66.9;
    let links = [(0.20, 0.60), (0.15, 0.40), (0.102, 0.20)].map(|(length, mass)| ChainLink {
        length,
        mass,
        damping: 0.05,
        armature: rotor,
    });
    vertical_chain("slave_planar3", &links, PAPER_JOINT_LIMIT, 10.0)
        .expect("the paper's slave parameters are valid")
}

/// A chain of `n` equal links with the paper slave's total reach (0.452 m) and
/// total mass (1.2 kg), for scaling studies.
pub fn uniform_chain(n: usize) -> RobotModel {
    let rotor = 3.8e-7 * 66.9 * 66.9;
    let link = ChainLink {
        length: 0.452 / n as f64,
        mass: 1.2 / n as f64,
        damping: 0.05,
        armature: rotor,
    };
    vertical_chain(
        &format!("planar{n}"),
        &vec![link; n],
        PAPER_JOINT_LIMIT,
        10.0,
    )
    .expect("uniform chain parameters are valid")
}

/// A chain hanging in the vertical plane from its links; every joint limited to ±`limit` rad and ±`effort` N·m.
pub fn vertical_chain(
    name: &str,
    links: &[ChainLink],
    limit: f64,
    effort: f64,
) -> Result<RobotModel, ModelError> {
    let mut joints = Vec::with_capacity(links.len());
    let mut previous_length = 0.0;
    for (i, link) in links.iter().enumerate() {
        let l = link.length;
        let m = link.mass;
        // A square rod along y: m l²/12 about the joint axis z and about x, m w²/6 about y.
        let rod = m * l * l / 12.0;
        let body = Inertial {
            mass: m,
            com: Vector3::new(0.0, -0.5 * l, 0.0),
            inertia: Matrix3::from_diagonal(&Vector3::new(
                rod,
                m * LINK_THICKNESS * LINK_THICKNESS / 6.0,
                rod,
            )),
        };
        let origin = Isometry3::translation(0.0, -previous_length, 0.0);
        let joint = Joint::revolute(format!("joint{}", i + 1), origin, -Vector3::z(), body)?
            .with_limits(JointLimits {
                lower: -limit,
                upper: limit,
                effort,
                velocity: 10.0,
            })?
            .with_damping(link.damping)?
            .with_armature(link.armature)?;
        joints.push(joint);
        previous_length = l;
    }
    RobotModel::new(
        name,
        "base",
        "tool",
        joints,
        Isometry3::translation(0.0, -previous_length, 0.0),
        Vector3::new(0.0, -9.81, 0.0),
    )
}

/// A 4-joint spatial chain that takes every general path: a yaw, a pitch about a turned
/// origin, a prismatic slide along a skew axis and a revolute joint about a skew axis, with
/// full inertia tensors, viscous friction and rotor inertia; gravity along −z. For checks of
/// the general algorithms (it is not planar).
pub fn spatial_chain() -> RobotModel {
    let body = |m: f64, c: [f64; 3], d: [f64; 3], off: f64| Inertial {
        mass: m,
        com: Vector3::from(c),
        inertia: Matrix3::new(d[0], off, -off, off, d[1], 0.5 * off, -off, 0.5 * off, d[2]),
    };
    let pose = |xyz: [f64; 3], rpy: [f64; 3]| {
        Isometry3::from_parts(
            Translation3::new(xyz[0], xyz[1], xyz[2]),
            UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
        )
    };
    let joints = vec![
        Joint::revolute(
            "yaw",
            pose([0.0, 0.0, 0.1], [0.0, 0.0, 0.0]),
            Vector3::z(),
            body(2.0, [0.01, 0.0, 0.1], [0.02, 0.025, 0.01], 0.001),
        )
        .expect("a valid joint"),
        Joint::revolute(
            "pitch",
            pose([0.0, 0.05, 0.2], [0.3, -0.2, 0.1]),
            Vector3::y(),
            body(1.5, [0.0, 0.02, 0.15], [0.015, 0.012, 0.004], 0.0005),
        )
        .expect("a valid joint")
        .with_damping(0.1)
        .expect("a valid joint"),
        Joint::new(
            "slide",
            JointKind::Prismatic,
            pose([0.0, 0.0, 0.3], [0.0, 0.4, 0.0]),
            Vector3::new(0.2, 0.1, 1.0),
            body(0.8, [0.0, 0.01, 0.05], [0.004, 0.004, 0.001], 0.0002),
        )
        .expect("a valid joint")
        .with_damping(2.0)
        .expect("a valid joint"),
        Joint::revolute(
            "wrist",
            pose([0.02, 0.0, 0.1], [0.0, 0.0, 0.7]),
            Vector3::new(1.0, 1.0, 0.3),
            body(0.4, [0.03, 0.0, 0.02], [0.001, 0.0012, 0.0009], 0.0001),
        )
        .expect("a valid joint")
        .with_armature(0.01)
        .expect("a valid joint"),
    ];
    RobotModel::new(
        "spatial4",
        "base",
        "tool",
        joints,
        Isometry3::translation(0.05, 0.0, 0.08),
        Vector3::new(0.0, 0.0, -9.81),
    )
    .expect("a valid joint")
}
