//! The immutable description of a serial chain.

use nalgebra::{Isometry3, Vector3};

use super::{Joint, PlanarChain};
use crate::ModelError;

/// A serial chain from a base link (the world frame W) to a tool frame E.
///
/// Immutable once built; all per-evaluation memory lives in [`super::RobotData`].
#[derive(Debug, Clone)]
pub struct RobotModel {
    /// Name of the robot.
    pub name: String,
    /// Name of the base link (world frame W).
    pub base: String,
    /// Name of the tool link (frame E).
    pub tool: String,
    /// Moving joints from the base to the tool (n). Their bodies, limits, friction and rotor
    /// inertia may be edited after the model is built; their kinds, origins and axes are read
    /// once, when it is built (by each [`Joint`] and for the planar kernel): build a new model to
    /// change them.
    pub joints: Vec<Joint>,
    /// Pose of the tool frame in the last joint's body frame, X_BE.
    pub tool_offset: Isometry3<f64>,
    /// Gravitational acceleration in W (m/s²).
    pub gravity: Vector3<f64>,
    /// The in-plane geometry of a planar chain (every joint revolute about ±z, every origin
    /// rotation about z), found once when the model is built: the dynamics then run in planar
    /// spatial algebra ([`crate::dynamics::planar_chain`]). `None` for any other chain.
    planar: Option<PlanarChain>,
}

impl RobotModel {
    /// Most moving joints a chain may have (the algorithms' fixed-size scratch).
    pub const MAX_DOF: usize = 64;

    /// Builds a model, checking that the chain has between one and [`RobotModel::MAX_DOF`]
    /// moving joints and that gravity is finite.
    pub fn new(
        name: impl Into<String>,
        base: impl Into<String>,
        tool: impl Into<String>,
        joints: Vec<Joint>,
        tool_offset: Isometry3<f64>,
        gravity: Vector3<f64>,
    ) -> Result<Self, ModelError> {
        let (base, tool) = (base.into(), tool.into());
        if joints.is_empty() {
            return Err(ModelError::NoJoints { base, tool });
        }
        if joints.len() > Self::MAX_DOF {
            return Err(ModelError::TooManyJoints {
                base,
                tool,
                count: joints.len(),
                max: Self::MAX_DOF,
            });
        }
        let planar = PlanarChain::detect(&joints);
        let model = Self {
            name: name.into(),
            base,
            tool,
            joints,
            tool_offset,
            gravity,
            planar,
        };
        model.check_gravity(&model.gravity)?;
        Ok(model)
    }

    fn check_gravity(&self, g: &Vector3<f64>) -> Result<(), ModelError> {
        crate::error::check_vector("gravity", g.as_slice(), 3)
    }

    /// The same robot under another gravity vector (m/s², in W).
    pub fn with_gravity(mut self, gravity: Vector3<f64>) -> Result<Self, ModelError> {
        self.check_gravity(&gravity)?;
        self.gravity = gravity;
        Ok(self)
    }

    /// Whether the chain is planar and its dynamics run in planar spatial algebra (see
    /// [`crate::dynamics::planar_chain`]), its kinematics in plane geometry (see
    /// [`crate::kinematics::planar`]).
    pub fn is_planar(&self) -> bool {
        self.planar.is_some()
    }

    /// The same model with its dynamics and kinematics computed by the general (6-D, 3-D)
    /// algorithms even if it is planar: the reference the planar kernel and the planar
    /// kinematics are checked and benchmarked against.
    pub fn without_planar_kernel(mut self) -> Self {
        self.planar = None;
        self
    }

    /// The in-plane geometry of a planar chain (see [`RobotModel::is_planar`]).
    pub(crate) fn planar_chain(&self) -> Option<&PlanarChain> {
        self.planar.as_ref()
    }

    /// Number of joints n (= nq = nv).
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Checks a joint-space vector (length n, finite).
    pub fn check_joint_vector(&self, what: &'static str, x: &[f64]) -> Result<(), ModelError> {
        crate::error::check_vector(what, x, self.dof())
    }

    /// Effort limits (n), infinite where the model has none.
    pub fn effort_limits(&self) -> impl Iterator<Item = f64> + '_ {
        self.joints.iter().map(|j| j.limits.effort)
    }

    /// Total mass of the moving bodies (kg).
    pub fn total_mass(&self) -> f64 {
        self.joints.iter().map(|j| j.body.mass).sum()
    }
}
