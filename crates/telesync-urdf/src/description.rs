//! A URDF as telesync reads it: every link and joint with the line it stands on, whatever the
//! chain later taken from it.

use std::collections::HashMap;
use std::path::PathBuf;

use nalgebra::{Isometry3, Matrix3, Vector3};

use crate::transmission::Actuator;
use crate::Warning;

/// A parsed URDF: the links and joints of its tree, and what was not read.
#[derive(Debug, Clone)]
pub struct Urdf {
    /// The file, as errors name it.
    pub file: PathBuf,
    /// `<robot name>`.
    pub name: String,
    pub links: Vec<Link>,
    pub joints: Vec<UrdfJoint>,
    /// Elements that do not change a chain's dynamics, skipped.
    pub ignored: Vec<Ignored>,
    /// Things used other than as written (a massless link's tensor dropped, friction).
    pub warnings: Vec<Warning>,
    /// Reflected rotor inertia by joint name, from Drake `<transmission>`s.
    pub(crate) actuators: HashMap<String, Actuator>,
    /// Link name → index in `links`.
    pub(crate) link_index: HashMap<String, usize>,
    /// Child link name → index in `joints` of the joint above it.
    pub(crate) parent_joint: HashMap<String, usize>,
}

/// A `<link>`.
#[derive(Debug, Clone)]
pub struct Link {
    pub name: String,
    pub line: u32,
    /// `None` for a link without `<inertial>` or with mass 0: a frame.
    pub inertial: Option<LinkInertial>,
}

/// A link's `<inertial>` with mass > 0.
#[derive(Debug, Clone)]
pub struct LinkInertial {
    /// Pose of the inertial frame in the link frame (`<origin>`).
    pub origin: Isometry3<f64>,
    /// Mass (kg), > 0 once checked; the file's value as written.
    pub mass: f64,
    pub mass_line: u32,
    /// Rotational inertia about the centre of mass, inertial-frame axes (kg·m²).
    pub inertia: Matrix3<f64>,
    pub inertia_line: u32,
}

/// The joint types of URDF.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointType {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    Floating,
    Planar,
}

impl JointType {
    /// URDF's name of the type.
    pub fn name(self) -> &'static str {
        match self {
            Self::Revolute => "revolute",
            Self::Continuous => "continuous",
            Self::Prismatic => "prismatic",
            Self::Fixed => "fixed",
            Self::Floating => "floating",
            Self::Planar => "planar",
        }
    }

    /// Whether the joint has a degree of freedom.
    pub fn moves(self) -> bool {
        self != Self::Fixed
    }
}

/// A `<joint>`.
#[derive(Debug, Clone)]
pub struct UrdfJoint {
    pub name: String,
    pub line: u32,
    pub kind: JointType,
    pub parent: String,
    pub child: String,
    /// Pose of the joint frame in the parent link frame (`<origin>`, rpy as fixed x-y-z axes).
    pub origin: Isometry3<f64>,
    /// `<axis xyz>`, (1, 0, 0) if absent; not normalized.
    pub axis: Vector3<f64>,
    pub axis_line: u32,
    pub limit: Option<Limit>,
    /// Viscous friction (N·m·s/rad or N·s/m) from `<dynamics damping>`.
    pub damping: f64,
    /// Coulomb friction from `<dynamics friction>` (not modelled).
    pub friction: f64,
    pub dynamics_line: u32,
    /// The joint this one mimics (`<mimic joint>`), and the line of `<mimic>`.
    pub mimic: Option<(String, u32)>,
}

/// A `<limit>`: absent attributes are `None`.
#[derive(Debug, Clone, Copy)]
pub struct Limit {
    pub line: u32,
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    pub effort: Option<f64>,
    pub velocity: Option<f64>,
}

/// An element skipped because it does not change the dynamics of a chain.
#[derive(Debug, Clone, PartialEq)]
pub struct Ignored {
    /// Tag name (local part, without namespace prefix).
    pub element: String,
    pub line: u32,
    pub reason: &'static str,
}
