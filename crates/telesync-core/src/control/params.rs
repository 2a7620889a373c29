//! The controller's constant parameters.

use thiserror::Error;

/// Which point of each link the obstacle term measures from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObstacleDistance {
    /// The far end of each link, the paper's eq (19) (default).
    LinkEnd,
    /// The closest point of each link segment to the obstacle.
    ClosestPoint,
}

/// How the sensitivity equation Ṡ = A S + B is stepped (see [`super::SensitivityIntegrator`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensitivityScheme {
    /// Implicit trapezoid on the whole linear equation, A from a 2n-direction dual pass.
    ImplicitTrapezoid,
    /// Trapezoid on the stiff PID-and-friction part, explicit on the rest, from an n-direction
    /// pass along S that also gives ∇I_a: about half the cost.
    ImplicitExplicit,
}

/// Gains and parameters of the controller (Table 2 and section 6 of the paper by default).
///
/// m = number of task axes, n = number of joints. Per-axis and per-joint vectors must have
/// those lengths; [`ControllerParams::validate`] checks it.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerParams {
    /// Task axes: indices (0 = x, 1 = y, 2 = z) of the tool-position coordinates controlled (m).
    pub task_axes: Vec<usize>,
    /// Proportional gains K_P (m, N/m).
    pub kp: Vec<f64>,
    /// Derivative gains K_D (m, N·s/m).
    pub kd: Vec<f64>,
    /// Integral gains K_I (m, N/(m·s)).
    pub ki: Vec<f64>,
    /// Gradient-flow gains Γ (n).
    pub gamma: Vec<f64>,
    /// Obstacle-potential weights α_i (n, one per link).
    pub alpha: Vec<f64>,
    /// Obstacle-potential offsets ρ_i (n, m²).
    pub rho: Vec<f64>,
    /// Joint-limit barrier weights μ_i (n).
    pub mu: Vec<f64>,
    /// Half-ranges q*_i of the joint-limit barrier (n, rad): joint i is kept inside
    /// center_i ± q*_i. The paper's limits are symmetric (center 0).
    pub joint_limit: Vec<f64>,
    /// Centres of the joint ranges (n, rad); zeros for the paper's symmetric limits.
    pub joint_center: Vec<f64>,
    /// Within this distance of q* (rad) the barrier continues as its second-order Taylor
    /// polynomial, so that it is finite, convex and pushes inward everywhere, also beyond q*.
    pub barrier_margin: f64,
    /// Control period (s).
    pub period: f64,
    /// Master → target map: X_target = scale · X_M(axes) + offset.
    pub master_scale: f64,
    /// Offset of the master → target map (m entries, m).
    pub master_offset: Vec<f64>,
    /// Time constant of the first-order filter on the master's differentiated position (s); 0
    /// for the raw backward difference.
    pub master_velocity_filter: f64,
    /// Point of each link the obstacle term uses.
    pub obstacle_distance: ObstacleDistance,
    /// Half-width of the links for clearances (m).
    pub link_radius: f64,
    /// Largest |S| entry kept; beyond it S is scaled back and the step reports it.
    pub sensitivity_limit: f64,
    /// Whether the optimal term runs (false: τ_O ≡ 0, the PID alone).
    pub optimal_term: bool,
    /// Adds the model's gravity torque G(q) to τ (not in the paper, whose planar slave holds
    /// itself up through the PID; a spatial arm such as `arm7` needs it).
    pub gravity_compensation: bool,
    /// How the sensitivities are integrated.
    pub sensitivity_scheme: SensitivityScheme,
    /// Joint damping K_N in the task's null space (N·m·s/rad, ≥ 0): the term −K_N N(q) q̇ of
    /// the control torque, N the projector onto the null space of the task Jacobian (see
    /// `null_space.rs`). Not in the paper (0, its default); a redundant slave under gravity
    /// compensation needs it, or its null space is held by joint friction alone.
    pub null_space_damping: f64,
}

/// Largest null-space damping K_N accepted (N·m·s/rad): far beyond what any shipped arm needs
/// (a Panda's null space settles in tens of milliseconds at K_N = 10), and small enough that
/// K_N N q̇ stays a torque at any speed the joints can reach.
pub const MAX_NULL_SPACE_DAMPING: f64 = 1e4;

/// A parameter set that cannot drive the given robot.
#[derive(Debug, Clone, Error, PartialEq)]
#[error("controller parameter `{name}`: {message}")]
pub struct ParamError {
    pub name: &'static str,
    pub message: String,
}

impl ControllerParams {
    /// The paper's parameters for an n-joint slave writing in the x-y plane: K_P = 1000,
    /// K_D = 70, K_I = 50, Γ = 0.1, α = 0.002, ρ = 0.001, μ = 0.01, q* = 2.618 rad, 2 ms, master
    /// scale 0.75 and offset (0.05, −0.1) m; the implicit–explicit sensitivity step.
    pub fn paper(n: usize) -> Self {
        Self {
            task_axes: vec![0, 1],
            kp: vec![1000.0; 2],
            kd: vec![70.0; 2],
            ki: vec![50.0; 2],
            gamma: vec![0.1; n],
            alpha: vec![0.002; n],
            rho: vec![0.001; n],
            mu: vec![0.01; n],
            joint_limit: vec![2.618; n],
            joint_center: vec![0.0; n],
            barrier_margin: 0.02,
            period: 0.002,
            master_scale: 0.75,
            master_offset: vec![0.05, -0.1],
            master_velocity_filter: 0.01,
            obstacle_distance: ObstacleDistance::LinkEnd,
            link_radius: 0.01,
            sensitivity_limit: 1e3,
            optimal_term: true,
            gravity_compensation: false,
            sensitivity_scheme: SensitivityScheme::ImplicitExplicit,
            null_space_damping: 0.0,
        }
    }

    /// Number of task axes m.
    pub fn task_dim(&self) -> usize {
        self.task_axes.len()
    }

    /// Checks sizes and ranges against an n-joint robot; errors name the parameter and both sizes.
    pub fn validate(&self, n: usize) -> Result<(), ParamError> {
        self.validate_task_axes(n)?;
        self.validate_vectors(n)?;
        self.validate_scalars()
    }

    /// 1 to 3 distinct axes among x, y, z, no more than the robot has joints.
    fn validate_task_axes(&self, n: usize) -> Result<(), ParamError> {
        let axes = &self.task_axes;
        let m = axes.len();
        if m == 0 || m > 3 || axes.iter().any(|&a| a > 2) {
            let message = format!("{axes:?}: expected 1 to 3 distinct axes among 0, 1, 2");
            return param_error("task_axes", message);
        }
        if (0..m).any(|i| axes[..i].contains(&axes[i])) {
            return param_error("task_axes", format!("{axes:?} repeats an axis"));
        }
        if m > n {
            let message = format!("{m} task axes need at least {m} joints, the robot has {n}");
            return param_error("task_axes", message);
        }
        Ok(())
    }

    /// The per-axis (m) and per-joint (n) vectors: their lengths, finite entries and signs.
    fn validate_vectors(&self, n: usize) -> Result<(), ParamError> {
        let m = self.task_axes.len();
        let sized: [(&'static str, &Vec<f64>, usize); 10] = [
            ("joint_center", &self.joint_center, n),
            ("kp", &self.kp, m),
            ("kd", &self.kd, m),
            ("ki", &self.ki, m),
            ("master_offset", &self.master_offset, m),
            ("gamma", &self.gamma, n),
            ("alpha", &self.alpha, n),
            ("rho", &self.rho, n),
            ("mu", &self.mu, n),
            ("joint_limit", &self.joint_limit, n),
        ];
        for (name, values, required) in sized {
            if values.len() != required {
                let message = format!("|{name}| = {}, the robot needs {required}", values.len());
                return param_error(name, message);
            }
            if values.iter().any(|v| !v.is_finite()) {
                return param_error(name, format!("{values:?} has a non-finite entry"));
            }
        }
        let non_negative: [(&'static str, &Vec<f64>); 6] = [
            ("kp", &self.kp),
            ("kd", &self.kd),
            ("ki", &self.ki),
            ("gamma", &self.gamma),
            ("alpha", &self.alpha),
            ("mu", &self.mu),
        ];
        for (name, values) in non_negative {
            if values.iter().any(|&v| v < 0.0) {
                return param_error(name, format!("{values:?}: gains must be ≥ 0"));
            }
        }
        if self.rho.iter().any(|&v| v <= 0.0) {
            let message = format!(
                "{:?}: must be > 0 (it bounds the obstacle potential)",
                self.rho
            );
            return param_error("rho", message);
        }
        if self.joint_limit.iter().any(|&v| v <= 0.0) {
            let message = format!("{:?}: q* must be > 0", self.joint_limit);
            return param_error("joint_limit", message);
        }
        Ok(())
    }

    /// The scalar parameters: finite and in range (checked after the vectors: the barrier
    /// margin must lie below every q*).
    fn validate_scalars(&self) -> Result<(), ParamError> {
        let margin_fits =
            self.barrier_margin > 0.0 && self.joint_limit.iter().all(|&l| self.barrier_margin < l);
        let scalars: [(&'static str, f64, bool); 7] = [
            ("period", self.period, self.period > 0.0),
            ("barrier_margin", self.barrier_margin, margin_fits),
            ("master_scale", self.master_scale, true),
            (
                "master_velocity_filter",
                self.master_velocity_filter,
                self.master_velocity_filter >= 0.0,
            ),
            ("link_radius", self.link_radius, self.link_radius >= 0.0),
            (
                "sensitivity_limit",
                self.sensitivity_limit,
                self.sensitivity_limit > 0.0,
            ),
            (
                "null_space_damping",
                self.null_space_damping,
                (0.0..=MAX_NULL_SPACE_DAMPING).contains(&self.null_space_damping),
            ),
        ];
        for (name, value, in_range) in scalars {
            if !(value.is_finite() && in_range) {
                let expected = match name {
                    "null_space_damping" => {
                        format!(" (expected 0 ≤ K_N ≤ {MAX_NULL_SPACE_DAMPING} N·m·s/rad)")
                    }
                    _ => String::new(),
                };
                return param_error(name, format!("{value} is out of range{expected}"));
            }
        }
        Ok(())
    }
}

fn param_error(name: &'static str, message: String) -> Result<(), ParamError> {
    Err(ParamError { name, message })
}
