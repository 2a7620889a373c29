//! The guard's settings and their sizing from the model: a_i = ½ (τ_b,i − Ḡ_i) / M̄_ii from the
//! bounds M̄_ii ≥ M_ii(q) and Ḡ_i ≥ |G_i(q)| over every pose (`docs/guard.md`, "The deceleration").

use crate::control::ControllerParams;
use crate::model::JointKind;
use crate::RobotModel;

/// Settings of the joint-limit guard (n = number of joints).
#[derive(Debug, Clone, PartialEq)]
pub struct LimitGuardParams {
    /// Whether the guard acts (on by default).
    pub enabled: bool,
    /// Deceleration a_i the braking envelope assumes (n, rad/s² or m/s²).
    pub deceleration: Vec<f64>,
    /// Distance δ kept from each limit (rad or m): the envelope stops joints at c ± (q* − δ).
    pub margin: f64,
    /// Time T_w of the blending band (s): the brake ramps in over the speeds a T_w below the
    /// braking parabola.
    pub band: f64,
    /// Speed v̄_i each joint is held to (n, rad/s or m/s; infinite: none): the brake also ramps
    /// in over the speeds a_i T_w below v̄_i, against the velocity.
    pub speed_limit: Vec<f64>,
}

/// Acceleration assumed, for a joint without an effort limit, to size its brake (rad/s²).
pub const UNLIMITED_JOINT_BRAKE_ACCELERATION: f64 = 50.0;

/// The torque τ_b,i each joint can brake with (n, N·m or N): its effort limit, or, where the model
/// has none, Ḡ_i + M̄_ii · `UNLIMITED_JOINT_BRAKE_ACCELERATION` (50 rad/s²; see [`diagonal_inertia_bound`]).
pub fn brake_torques(model: &RobotModel) -> Vec<f64> {
    model
        .joints
        .iter()
        .zip(diagonal_inertia_bound(model))
        .map(|(joint, (inertia, gravity))| {
            let effort = joint.limits.effort;
            if effort.is_finite() {
                effort
            } else {
                gravity + inertia * UNLIMITED_JOINT_BRAKE_ACCELERATION
            }
        })
        .collect()
}

impl LimitGuardParams {
    /// The guard for `model` under `params`: a_i = ½ (τ_b,i − Ḡ_i) / M̄_ii from the
    /// [`brake_torques`] (`docs/guard.md`), δ = 0.05 rad (or a fifth of the smallest q*), and
    /// a band of five control periods; v̄ the model's velocity limits (infinite where it has none).
    pub fn for_model(model: &RobotModel, params: &ControllerParams) -> Self {
        let deceleration = brake_torques(model)
            .into_iter()
            .zip(diagonal_inertia_bound(model))
            .map(|(brake, (inertia, gravity))| {
                let spare = if brake > gravity {
                    0.5 * (brake - gravity)
                } else {
                    0.05 * brake
                };
                spare / inertia
            })
            .collect();
        let smallest_range = params
            .joint_limit
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        Self {
            enabled: true,
            deceleration,
            margin: 0.05_f64.min(0.2 * smallest_range),
            band: 5.0 * params.period,
            speed_limit: model.joints.iter().map(|j| j.limits.velocity).collect(),
        }
    }

    /// Checks sizes and ranges for an n-joint robot with the efforts of `model`.
    pub fn validate(&self, model: &RobotModel, params: &ControllerParams) -> Result<(), String> {
        let n = model.dof();
        if self.deceleration.len() != n {
            return Err(format!(
                "deceleration has {} entries, the robot needs {n}",
                self.deceleration.len()
            ));
        }
        for (i, &a) in self.deceleration.iter().enumerate() {
            if !(a.is_finite() && a > 0.0) {
                return Err(format!("deceleration[{i}] = {a}: expected a finite a > 0"));
            }
        }
        let within = params.joint_limit.iter().all(|&l| self.margin < l);
        if !(self.margin.is_finite() && self.margin >= 0.0 && within) {
            return Err(format!(
                "margin = {}: expected 0 ≤ δ < every q* {:?}",
                self.margin, params.joint_limit
            ));
        }
        if !(self.band.is_finite() && self.band > 0.0) {
            return Err(format!("band = {} s: expected a finite T_w > 0", self.band));
        }
        if self.speed_limit.len() != n {
            return Err(format!(
                "speed_limit has {} entries, the robot needs {n}",
                self.speed_limit.len()
            ));
        }
        for (i, &s) in self.speed_limit.iter().enumerate() {
            if !(s > 0.0) {
                return Err(format!(
                    "speed_limit[{i}] = {s}: expected v̄ > 0 (infinite: none)"
                ));
            }
        }
        Ok(())
    }
}

/// Bounds (M̄_ii, Ḡ_i) of each joint's diagonal inertia and gravity torque over every pose.
///
/// For a revolute joint i, body k ≥ i has its centre of mass within
/// r_ik = Σ_{l=i+1..k} |p_l| + |c_k| of joint i's origin (p_l the joint origins' translations,
/// c_k the body's centre of mass in its frame; a prismatic joint l between them adds its largest
/// |limit|), hence within r_ik of joint i's axis, and
///
///   M_ii = armature_i + Σ_k (a_iᵀ I_k a_i + m_k ρ_ik²) ≤ armature_i + Σ_k (tr I_k + m_k r_ik²),
///   |G_i| = |Σ_k m_k (a_i × ρ_ik) · g| ≤ |g| Σ_k m_k r_ik,
///
/// (tr I_k ≥ the largest eigenvalue of a positive semi-definite inertia). For a prismatic joint
/// M_ii = armature_i + Σ_k m_k and |G_i| ≤ |g| Σ_k m_k.
pub fn diagonal_inertia_bound(model: &RobotModel) -> Vec<(f64, f64)> {
    let n = model.dof();
    let g = model.gravity.norm();
    (0..n)
        .map(|i| {
            let joint = &model.joints[i];
            let mut inertia = joint.armature;
            let mut gravity = 0.0;
            let mut path = 0.0;
            for k in i..n {
                let body = &model.joints[k];
                if k > i {
                    path += body.origin.translation.vector.norm();
                    if matches!(body.kind, JointKind::Prismatic) {
                        path += body.limits.lower.abs().max(body.limits.upper.abs());
                    }
                }
                let m = body.body.mass;
                match joint.kind {
                    JointKind::Prismatic => {
                        inertia += m;
                        gravity += g * m;
                    }
                    JointKind::Revolute { .. } => {
                        let r = path + body.body.com.norm();
                        inertia += body.body.inertia.trace() + m * r * r;
                        gravity += g * m * r;
                    }
                }
            }
            (inertia.max(f64::MIN_POSITIVE), gravity)
        })
        .collect()
}
