//! Random planar chains for the tests of the planar paths (kernel, kinematics, the plant's stack
//! kernel): joints about ±z of frames shifted in 3-D and turned about z, bodies with 3-D centres
//! of mass and products of inertia, friction and rotor inertia. Included by `#[path]`.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use proptest::prelude::*;
use telesync_core::{Inertial, Joint, RobotModel};

/// One random link: where its joint sits in the parent frame (with an out-of-plane offset z and
/// a turn θ₀ about z), the joint's axis sign, and the body (mass, 3-D centre of mass, principal
/// moments and the rotation that gives them products of inertia), friction and rotor inertia.
#[derive(Debug, Clone)]
pub struct Link {
    pub offset: [f64; 3],
    pub turn: Option<f64>,
    pub axis_up: bool,
    pub mass: f64,
    pub com: [f64; 3],
    pub moments: [f64; 3],
    pub principal_axes: [f64; 3],
    pub damping: f64,
    pub armature: f64,
}

pub fn link() -> impl Strategy<Value = Link> {
    (
        (
            prop::array::uniform3(-0.3..0.3f64),
            prop::option::of(-3.1..3.1f64),
            any::<bool>(),
        ),
        (
            0.05..2.0f64,
            prop::array::uniform3(-0.2..0.2f64),
            prop::array::uniform3(0.001..0.05f64),
            prop::array::uniform3(-3.1..3.1f64),
        ),
        (0.0..0.5f64, 0.0..0.1f64),
    )
        .prop_map(
            |((offset, turn, axis_up), (mass, com, m, principal_axes), (damping, armature))| {
                // Principal moments of a box: I₁ = m(b² + c²)/12 etc. obey the triangle inequality.
                let moments = [m[1] + m[2], m[0] + m[2], m[0] + m[1]];
                Link {
                    offset,
                    turn,
                    axis_up,
                    mass,
                    com,
                    moments,
                    principal_axes,
                    damping,
                    armature,
                }
            },
        )
}

/// The inertia tensor about the centre of mass: R diag(I₁, I₂, I₃) Rᵀ.
pub fn inertia(link: &Link) -> Matrix3<f64> {
    let [r, p, y] = link.principal_axes;
    let rot = Rotation3::from_euler_angles(r, p, y).into_inner();
    rot * Matrix3::from_diagonal(&Vector3::from(link.moments)) * rot.transpose()
}

/// The chain of `links`, its tool at `tool` in the last body, under `gravity` (m/s²).
pub fn chain_of(links: &[Link], tool: Isometry3<f64>, gravity: [f64; 3]) -> RobotModel {
    let joints = links
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let origin = Isometry3::from_parts(
                Translation3::new(l.offset[0], l.offset[1], l.offset[2]),
                UnitQuaternion::from_euler_angles(0.0, 0.0, l.turn.unwrap_or(0.0)),
            );
            let axis = if l.axis_up {
                Vector3::z()
            } else {
                -Vector3::z()
            };
            let body = Inertial {
                mass: l.mass,
                com: Vector3::from(l.com),
                inertia: inertia(l),
            };
            Joint::revolute(format!("joint{i}"), origin, axis, body)
                .unwrap()
                .with_damping(l.damping)
                .unwrap()
                .with_armature(l.armature)
                .unwrap()
        })
        .collect();
    RobotModel::new(
        "random_planar",
        "base",
        "tool",
        joints,
        tool,
        Vector3::from(gravity),
    )
    .unwrap()
}
