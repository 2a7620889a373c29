//! Khatib's potential field (1986, "Real-time obstacle avoidance for manipulators and mobile
//! robots"), added to the shared Cartesian PID.
//!
//! For link i and obstacle k, p_ik is the closest point of the link segment to the obstacle
//! centre o_k, d_ik = |p_ik − o_k| − r_k − w its clearance and u_ik = (p_ik − o_k)/|p_ik − o_k|.
//! The FIRAS potential, active within the range of influence d₀,
//!
//!   U_ik = ½ η (1/d_ik − 1/d₀)²  (d_ik ≤ d₀),  0 beyond,
//!
//! pushes p_ik away with F_ik = −∇_p U_ik = η (1/d_ik − 1/d₀)/d_ik² · u_ik, mapped to the joints
//! through that point's Jacobian J_ik (held on the link): τ_rep = Σ J_ikᵀ F_ik. By the envelope
//! theorem (the closest point minimizes the distance along the segment) this is exactly −∇_q U.
//! Each joint adds the same form on its distance ρ to either limit (centre ± q* of the
//! controller's parameters, range ρ₀), U = ½ η_q (1/ρ − 1/ρ₀)². Distances below `min_distance`
//! are read as `min_distance`, so that the force stays finite in contact (the effort cut bounds
//! the torque anyway).
//!
//! τ = τ_task + τ_rep, or, with `null_space`, τ = τ_task + N τ_rep with the dynamically consistent
//! projector N = I − Jᵀ J̄ᵀ, J̄ = M⁻¹Jᵀ(J M⁻¹ Jᵀ)⁻¹ (J the task Jacobian): the avoidance then
//! does not accelerate the tool, and the task takes the hit when the obstacle is on the tool's
//! own path. τ goes through the safety layer of every method ([`TaskPid::finish`]: τ_rep on the
//! box of the paper's τ_O, the effort cut, the joint-limit guard); the report's `tau_o` holds
//! the avoidance torque actually added.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::closest_point_on_segment;
use super::task_pid::{TaskPid, TaskPidMethod, Tracking};
use super::{
    ControlInput, ControllerParams, ObstacleObservation, ParamError, SafetyParams, StepError,
};
use crate::cholesky;
use crate::dynamics::mass_matrix_at_kinematics;
use crate::kinematics::forward_kinematics;
use crate::{JointKind, RobotData, RobotModel};

/// Gains and ranges of the potential field.
#[derive(Debug, Clone, PartialEq)]
pub struct PotentialFieldParams {
    /// η of the obstacle potential (N·m³).
    pub obstacle_gain: f64,
    /// Range of influence d₀ of an obstacle (m, clearance).
    pub influence: f64,
    /// η_q of the joint-limit potential (N·m·rad³ for a revolute joint).
    pub joint_gain: f64,
    /// Range of influence ρ₀ of a joint limit (rad).
    pub joint_influence: f64,
    /// Smallest distance the forces use (m or rad).
    pub min_distance: f64,
    /// Project the avoidance torque into the task's null space.
    pub null_space: bool,
}

impl Default for PotentialFieldParams {
    /// η = 2·10⁻⁵ N·m³ (20 N at 1 cm clearance with d₀ = 5 cm), d₀ = 5 cm, η_q = 10⁻³ N·m·rad³,
    /// ρ₀ = 0.2 rad, 1 mm floor, no projection.
    fn default() -> Self {
        Self {
            obstacle_gain: 2e-5,
            influence: 0.05,
            joint_gain: 1e-3,
            joint_influence: 0.2,
            min_distance: 1e-3,
            null_space: false,
        }
    }
}

impl PotentialFieldParams {
    fn validate(&self) -> Result<(), ParamError> {
        let checks: [(&'static str, f64); 5] = [
            ("obstacle_gain", self.obstacle_gain),
            ("influence", self.influence),
            ("joint_gain", self.joint_gain),
            ("joint_influence", self.joint_influence),
            ("min_distance", self.min_distance),
        ];
        for (name, value) in checks {
            if !(value.is_finite() && value > 0.0) {
                return Err(ParamError {
                    name,
                    message: format!("{value}: must be a positive number"),
                });
            }
        }
        if self.min_distance >= self.influence.min(self.joint_influence) {
            return Err(ParamError {
                name: "min_distance",
                message: format!(
                    "{} must be below both ranges of influence",
                    self.min_distance
                ),
            });
        }
        Ok(())
    }
}

/// ½ η (1/d − 1/d₀)² within d₀, 0 beyond; d floored at `floor`.
fn firas_potential(eta: f64, d: f64, d0: f64, floor: f64) -> f64 {
    if d > d0 {
        return 0.0;
    }
    let x = 1.0 / d.max(floor) - 1.0 / d0;
    0.5 * eta * x * x
}

/// The magnitude of −dU/dd: η (1/d − 1/d₀)/d² within d₀, 0 beyond; d floored at `floor`.
fn firas_force(eta: f64, d: f64, d0: f64, floor: f64) -> f64 {
    if d > d0 {
        return 0.0;
    }
    let d = d.max(floor);
    eta * (1.0 / d - 1.0 / d0) / (d * d)
}

/// Adds J_pᵀ f to `tau` (n): the joint torques of a force `f` (N) at the point `point` (m, world)
/// fixed on body `link`, from the kinematics in `data`. Column j ≤ link of J_p is
/// z_j × (p − p_j) for a revolute joint, z_j for a prismatic one; outboard joints do not move p.
pub fn add_point_force(
    model: &RobotModel,
    data: &RobotData<f64>,
    link: usize,
    point: &Vector3<f64>,
    force: &Vector3<f64>,
    tau: &mut [f64],
) {
    for (j, joint) in model.joints.iter().enumerate().take(link + 1) {
        let z = data.axis[j];
        let column = match joint.kind {
            JointKind::Revolute { .. } => z.cross(&(point - data.position[j])),
            JointKind::Prismatic => z,
        };
        tau[j] += column.dot(force);
    }
}

/// The potential field on top of the shared PID.
pub struct PotentialField {
    pid: TaskPid,
    field: PotentialFieldParams,
    data: RobotData<f64>,
    repulsion: DVector<f64>,
    scratch: DVector<f64>,
    minv_jt: DMatrix<f64>,
}

impl PotentialField {
    /// The field `field` on the PID of `params` for `slave`, with the default safety layer.
    pub fn new(
        slave: RobotModel,
        params: ControllerParams,
        field: PotentialFieldParams,
    ) -> Result<Self, ParamError> {
        let safety = SafetyParams::for_model(&slave, &params);
        Self::with_safety(slave, params, field, safety)
    }

    /// [`PotentialField::new`] with the given safety layer.
    pub fn with_safety(
        slave: RobotModel,
        params: ControllerParams,
        field: PotentialFieldParams,
        safety: SafetyParams,
    ) -> Result<Self, ParamError> {
        field.validate()?;
        let n = slave.dof();
        let m = params.task_dim();
        Ok(Self {
            data: RobotData::new(&slave),
            pid: TaskPid::with_safety(slave, params, safety)?,
            field,
            repulsion: DVector::zeros(n),
            scratch: DVector::zeros(n),
            minv_jt: DMatrix::zeros(n, m),
        })
    }

    pub fn field(&self) -> &PotentialFieldParams {
        &self.field
    }

    /// U(q) = Σ U_ik + Σ U_joint at joint positions `q` (J).
    pub fn potential(&mut self, q: &[f64], obstacles: &[ObstacleObservation]) -> f64 {
        let model = self.pid.model();
        let params = self.pid.params();
        forward_kinematics(model, &mut self.data, q);
        let f = &self.field;
        let mut u = 0.0;
        for i in 0..q.len() {
            for o in obstacles {
                let p = closest_point_on_segment(
                    &o.position,
                    &self.data.link_start[i],
                    &self.data.link_end[i],
                );
                let d = (p - o.position).norm() - o.radius - params.link_radius;
                u += firas_potential(f.obstacle_gain, d, f.influence, f.min_distance);
            }
            let (upper, lower) = limit_distances(params, i, q[i]);
            u += firas_potential(f.joint_gain, upper, f.joint_influence, f.min_distance);
            u += firas_potential(f.joint_gain, lower, f.joint_influence, f.min_distance);
        }
        u
    }

    /// τ_rep = −∇_q U at `q` (n, N·m), before any projection.
    pub fn repulsion(&mut self, q: &[f64], obstacles: &[ObstacleObservation]) -> &DVector<f64> {
        forward_kinematics(self.pid.model(), &mut self.data, q);
        Self::repulsion_at(
            self.pid.model(),
            self.pid.params(),
            &self.field,
            &self.data,
            q,
            obstacles,
            &mut self.repulsion,
        );
        &self.repulsion
    }

    fn repulsion_at(
        model: &RobotModel,
        params: &ControllerParams,
        f: &PotentialFieldParams,
        data: &RobotData<f64>,
        q: &[f64],
        obstacles: &[ObstacleObservation],
        out: &mut DVector<f64>,
    ) {
        out.fill(0.0);
        for i in 0..q.len() {
            for o in obstacles {
                let p =
                    closest_point_on_segment(&o.position, &data.link_start[i], &data.link_end[i]);
                let offset = p - o.position;
                let distance = offset.norm();
                if distance == 0.0 {
                    continue;
                }
                let d = distance - o.radius - params.link_radius;
                let magnitude = firas_force(f.obstacle_gain, d, f.influence, f.min_distance);
                if magnitude > 0.0 {
                    let force = offset * (magnitude / distance);
                    add_point_force(model, data, i, &p, &force, out.as_mut_slice());
                }
            }
            let (upper, lower) = limit_distances(params, i, q[i]);
            out[i] -= firas_force(f.joint_gain, upper, f.joint_influence, f.min_distance);
            out[i] += firas_force(f.joint_gain, lower, f.joint_influence, f.min_distance);
        }
    }

    /// N τ_rep = τ_rep − Jᵀ (J M⁻¹ Jᵀ)⁻¹ J M⁻¹ τ_rep in place, with M and J at the kinematics
    /// in `self.data` (forward kinematics and tool Jacobian done).
    fn project(&mut self) -> Result<(), StepError> {
        let model = self.pid.model();
        let params = self.pid.params();
        let m = params.task_dim();
        let n = self.repulsion.len();
        mass_matrix_at_kinematics(model, &mut self.data);
        cholesky::factor(&self.data.mass_matrix, &mut self.data.mass_cholesky)?;
        for (k, &axis) in params.task_axes.iter().enumerate() {
            for j in 0..n {
                self.minv_jt[(j, k)] = self.data.jacobian[(axis, j)];
            }
        }
        cholesky::solve_columns_in_place(&self.data.mass_cholesky, &mut self.minv_jt);
        // Λ⁻¹ = J M⁻¹ Jᵀ (m × m, padded with the identity to 3 × 3) and J M⁻¹ τ_rep.
        let mut inverse_inertia: Matrix3<f64> = Matrix3::identity();
        let mut task_accel = Vector3::zeros();
        self.scratch.copy_from(&self.repulsion);
        cholesky::solve_in_place(&self.data.mass_cholesky, &mut self.scratch);
        for (r, &axis) in params.task_axes.iter().enumerate() {
            for c in 0..m {
                inverse_inertia[(r, c)] = (0..n)
                    .map(|j| self.data.jacobian[(axis, j)] * self.minv_jt[(j, c)])
                    .sum::<f64>();
            }
            task_accel[r] = (0..n)
                .map(|j| self.data.jacobian[(axis, j)] * self.scratch[j])
                .sum::<f64>();
        }
        // Damped by 10⁻⁹ of its trace so that a task singularity does not blow up the solve.
        let damping = 1e-9 * inverse_inertia.trace().max(f64::MIN_POSITIVE);
        for k in 0..m {
            inverse_inertia[(k, k)] += damping;
        }
        let w = inverse_inertia
            .cholesky()
            .ok_or(StepError::NonFiniteTorque { index: 0 })?
            .solve(&task_accel);
        for j in 0..n {
            let mut correction = 0.0;
            for (k, &axis) in params.task_axes.iter().enumerate() {
                correction += self.data.jacobian[(axis, j)] * w[k];
            }
            self.repulsion[j] -= correction;
        }
        Ok(())
    }
}

impl TaskPidMethod for PotentialField {
    fn name(&self) -> &'static str {
        if self.field.null_space {
            "potential_field_null_space"
        } else {
            "potential_field"
        }
    }

    fn pid(&self) -> &TaskPid {
        &self.pid
    }

    fn pid_mut(&mut self) -> &mut TaskPid {
        &mut self.pid
    }

    /// τ = τ_task + τ_rep (or N τ_rep).
    fn command(&mut self, input: &ControlInput, _tracking: &Tracking) -> Result<(), StepError> {
        let model = self.pid.model();
        forward_kinematics(model, &mut self.data, input.q);
        crate::kinematics::tool_jacobian(model, &mut self.data);
        Self::repulsion_at(
            model,
            self.pid.params(),
            &self.field,
            &self.data,
            input.q,
            self.pid.obstacles(),
            &mut self.repulsion,
        );
        if self.field.null_space {
            self.project()?;
        }
        self.pid.command.copy_from(&self.pid.torque);
        self.pid.command += &self.repulsion;
        Ok(())
    }
}

/// Distances of joint i at `q` to its upper and lower limits (centre ± q*, rad).
fn limit_distances(params: &ControllerParams, i: usize, q: f64) -> (f64, f64) {
    let c = params.joint_center[i];
    let half = params.joint_limit[i];
    (c + half - q, q - (c - half))
}
