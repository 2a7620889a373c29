//! A control-barrier-function safety filter on the shared Cartesian PID (Ames et al., "Control
//! barrier functions: theory and applications", 2019; the operational-space form of Morton and
//! Pavone, arXiv 2503.06736, 2025).
//!
//! Safe set: h_ik(q) = |p_ik − o_k| − r_k − w − buffer ≥ 0 for link i and obstacle k (p_ik the
//! closest point of link i to the centre o_k, w the link half-width), and h = (c_i + q*_i −
//! margin) − q_i ≥ 0, h = q_i − (c_i − q*_i + margin) ≥ 0 for each joint (limits centre ± q*).
//! These have relative degree 2 and get the exponential barrier condition (Nguyen and Sreenath
//! 2016) ḧ + k₁ ḣ + k₀ h ≥ 0, k₁ = 2λ, k₀ = λ²; each finite joint velocity limit v̄_i gets
//! ḣ + λ h ≥ 0 on h = v̄_i ∓ q̇_i. For a link ḣ = u·(v_p − ȯ), ḧ = u·(J_p q̈ + J̇_p q̇) +
//! (|v_p|² − (u·v_p)²)/|p − o|, less (∂²f/∂t∂q q̇)²/∂²f/∂t² while the closest point slides
//! inside the link (u the unit vector from o to p, v_p = J_p q̇, f(q, t) = |p(q, t) − o|), and
//! q̈ = M⁻¹(τ − b) from the controller's model, so each condition is affine in τ:
//! (∇h M⁻¹) τ ≥ ∇h M⁻¹ b − (J̇ terms) − k₁ ḣ − k₀ h.
//!
//! Each joint also keeps the joint-limit guard ([`telesync_core::control::LimitGuard`]) silent
//! one period ahead: ±(q̇_i + T q̈_i) ≤ √(2 a_i d_±) − (1 + m) w_i and
//! ±(q̇_i + T q̈_i) ≤ v̄_i − (1 + m) min(w_i, v̄_i/2) (d_± the distance to the guard's inner lines,
//! w_i = a_i T_w its blending band, m = `envelope_margin`). Each tick the filter solves, with
//! Clarabel,
//!
//!   min ½ |τ − τ_task|² + Σ_s (½ w_s δ_s² + c_s δ_s)  s.t. every condition + δ_s ≥ its bound,
//!   δ_s ≥ 0, −τ_max ≤ τ ≤ τ_max,
//!
//! with a slack δ_o for the link–obstacle conditions and δ_j, `joint_slack_factor` times heavier,
//! for the joints'. A tick whose slack is used, or whose solve fails (the PID's torque is then
//! sent), is counted as relaxed; [`StepReport::tau_o`](telesync_core::control::StepReport::tau_o)
//! holds τ − τ_task. The torque then goes through the safety layer every method shares
//! ([`TaskPid::finish`]). Obstacle velocities come from [`ObstacleTrack`]; the centre is
//! predicted over the frame's age a and the margin grows by `prediction_doubt` |ȯ| a. The QP
//! allocates (Clarabel builds its solver each tick): this step is not allocation-free. The
//! reasons for each condition and default are in `docs/decisions.md`.

mod obstacle_track;
mod point_motion;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::{DMatrix, DVector};
use telesync_core::control::{
    add_point_force, ControlInput, ControllerParams, ParamError, SafetyParams, StepError, TaskPid,
    TaskPidMethod, Tracking,
};
use telesync_core::dynamics::forward_dynamics_at_kinematics;
use telesync_core::kinematics::forward_kinematics;
use telesync_core::{cholesky, RobotData, RobotModel};

pub use obstacle_track::{ObstacleTrack, TRACK_FRAMES};
pub use point_motion::point_motion;

/// Gains and margins of the filter.
#[derive(Debug, Clone, PartialEq)]
pub struct CbfParams {
    /// λ (1/s): k₁ = 2λ, k₀ = λ².
    pub lambda: f64,
    /// Extra clearance kept from every obstacle (m).
    pub buffer: f64,
    /// Distance kept inside each joint's limit q* (rad).
    pub joint_margin: f64,
    /// Quadratic weight w_δ of the slack.
    pub slack_weight: f64,
    /// Linear weight c_δ of the slack.
    pub slack_linear: f64,
    /// A slack above this counts the tick as relaxed.
    pub slack_tolerance: f64,
    /// Estimate each obstacle's velocity from its successive frames (matched by their order),
    /// and predict its centre over the frame's age; otherwise obstacles are held still.
    pub estimate_velocity: bool,
    /// Estimated speeds are capped at this (m/s), against a mismatched pair of frames.
    pub max_obstacle_speed: f64,
    /// The velocity is the least-squares slope of the frames of the last `velocity_window`
    /// seconds (at most [`TRACK_FRAMES`] frames; see [`ObstacleTrack`]).
    pub velocity_window: f64,
    /// The margin grows by this times |ȯ| × the frame's age (m): the predicted centre is off by
    /// that much when the obstacle has stopped since its frame.
    pub prediction_doubt: f64,
    /// Keep each joint within its model's velocity limit v̄_i (where finite), by the
    /// first-order barrier of the module doc.
    pub velocity_limits: bool,
    /// Keep each joint inside the joint-limit guard's envelope one control period ahead (its
    /// braking parabolas and speed limits, less their blending bands), so that the guard the
    /// filter's torque goes through stays silent (see the module doc).
    pub guard_envelope: bool,
    /// Share of the guard's blending band also kept free (0 to 1), against the solver's
    /// tolerance.
    pub envelope_margin: f64,
    /// Weight of the joints' slack relative to the obstacles' (≥ 1): where not every condition
    /// can hold, the joint conditions (which the guard enforces anyway) give way last.
    pub joint_slack_factor: f64,
    /// Anti-windup: while the filter changes the PID's torque, the PID's integral is held
    /// ([`TaskPid::hold_integral`]), so that a target behind an obstacle does not wind it up
    /// into a nominal torque that pushes the arm into the obstacle with the full effort.
    pub hold_integral: bool,
}

impl Default for CbfParams {
    /// λ = 15 /s, a 10 mm buffer, 0.05 rad inside q*, slack weights 10⁴ and 10³, obstacle
    /// velocities estimated over 0.2 s of frames (at most 1 m/s) with the margin grown by
    /// |ȯ| × the frame's age, the velocity limits and the guard's envelope kept (a tenth of its
    /// band free), the joints' slack 100 times the obstacles' weight, the PID's integral held
    /// while the filter acts. The buffer, the window and the margin's growth were chosen on
    /// the sweep with seed 1 (`docs/decisions.md`).
    fn default() -> Self {
        Self {
            lambda: 15.0,
            buffer: 0.01,
            joint_margin: 0.05,
            slack_weight: 1e4,
            slack_linear: 1e3,
            slack_tolerance: 1e-4,
            estimate_velocity: true,
            max_obstacle_speed: 1.0,
            velocity_window: 0.2,
            prediction_doubt: 1.0,
            velocity_limits: true,
            guard_envelope: true,
            envelope_margin: 0.1,
            joint_slack_factor: 100.0,
            hold_integral: true,
        }
    }
}

impl CbfParams {
    fn validate(&self) -> Result<(), ParamError> {
        let positive: [(&'static str, f64); 6] = [
            ("max_obstacle_speed", self.max_obstacle_speed),
            ("velocity_window", self.velocity_window),
            ("lambda", self.lambda),
            ("slack_weight", self.slack_weight),
            ("slack_linear", self.slack_linear),
            ("slack_tolerance", self.slack_tolerance),
        ];
        let non_negative: [(&'static str, f64); 3] = [
            ("buffer", self.buffer),
            ("joint_margin", self.joint_margin),
            ("prediction_doubt", self.prediction_doubt),
        ];
        if !(self.envelope_margin.is_finite() && (0.0..=1.0).contains(&self.envelope_margin)) {
            return Err(ParamError {
                name: "envelope_margin",
                message: format!("{}: must be within 0 to 1", self.envelope_margin),
            });
        }
        if !(self.joint_slack_factor.is_finite() && self.joint_slack_factor >= 1.0) {
            return Err(ParamError {
                name: "joint_slack_factor",
                message: format!("{}: must be ≥ 1", self.joint_slack_factor),
            });
        }
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ParamError {
                    name,
                    message: format!("{value}: must be a positive number"),
                });
            }
        }
        for (name, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ParamError {
                    name,
                    message: format!("{value}: must be ≥ 0"),
                });
            }
        }
        Ok(())
    }
}

/// h, ḣ and the drift of ḧ of one link–obstacle distance barrier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BarrierRates {
    /// h = |p − o| − margin (m).
    pub h: f64,
    /// ḣ = u·v_p (m/s), the obstacle held still.
    pub h_dot: f64,
    /// ḧ − ∇h q̈ (m/s²): u·J̇_p q̇ + (|v_p|² − ḣ²)/|p − o|, less the sliding term while the
    /// closest point is inside the link (see [`distance_barrier`]).
    pub drift: f64,
}

/// An obstacle as a barrier sees it: a centre moving at constant velocity, to be kept a margin
/// away from the link's axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MovingObstacle {
    /// Centre o (m, world frame).
    pub centre: nalgebra::Vector3<f64>,
    /// Its velocity (m/s, world frame), held constant.
    pub velocity: nalgebra::Vector3<f64>,
    /// The distance to keep between the centre and the link's axis (m): obstacle radius, link
    /// radius and buffer.
    pub margin: f64,
}

/// The barrier of link `link` and `obstacle`, at the kinematics in `data` and joint velocities
/// `v` (n, rad/s): its rates, and ∇h = J_pᵀ u into `gradient` (n). None when the centre lies on
/// the link's axis (u undefined).
pub fn distance_barrier(
    model: &RobotModel,
    data: &RobotData<f64>,
    link: usize,
    obstacle: &MovingObstacle,
    v: &[f64],
    gradient: &mut [f64],
) -> Option<BarrierRates> {
    let MovingObstacle {
        centre,
        velocity: centre_velocity,
        margin,
    } = *obstacle;
    let (a, b) = (data.link_start[link], data.link_end[link]);
    let e = b - a;
    let length2 = e.norm_squared();
    let t = if length2 > 0.0 {
        ((centre - a).dot(&e) / length2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let p = a + e * t;
    let offset = p - centre;
    let distance = offset.norm();
    if distance == 0.0 {
        return None;
    }
    let u = offset / distance;
    let (point_velocity, bias) = point_motion(model, data, link, &p, v);
    // Relative to the obstacle, which moves at constant velocity.
    let velocity = point_velocity - centre_velocity;
    let h_dot = u.dot(&velocity);
    gradient.fill(0.0);
    add_point_force(model, data, link, &p, &u, gradient);
    let mut drift = u.dot(&bias) + (velocity.norm_squared() - h_dot * h_dot) / distance;
    if t > 0.0 && t < 1.0 {
        // The closest point slides along the link: h = min_t f(q, t) curves less than f at
        // fixed t by (∂²f/∂t∂q q̇)² / ∂²f/∂t², with ∂f/∂t = u·e = 0 at the interior minimum,
        // ∂²f/∂t² = |e|²/|p − o| and ∂²f/∂t∂q q̇ = v_p·e/|p − o| + u·(v_b − v_a).
        let (va, _) = point_motion(model, data, link, &a, v);
        let (vb, _) = point_motion(model, data, link, &b, v);
        let mixed = velocity.dot(&e) / distance + u.dot(&(vb - va));
        drift -= mixed * mixed * distance / length2;
    }
    Some(BarrierRates {
        h: distance - margin,
        h_dot,
        drift,
    })
}

/// Which slack relaxes a condition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Slack {
    /// The link–obstacle barriers.
    Obstacle,
    /// The joint limits, the velocity limits and the guard's envelope.
    Joint,
}

/// One barrier condition a τ ≥ bound (n entries of a), relaxed by its slack.
#[derive(Debug, Clone)]
struct Condition {
    a: Vec<f64>,
    bound: f64,
    slack: Slack,
}

/// The conditions of one tick, their storage kept from tick to tick.
#[derive(Debug, Clone, Default)]
struct Conditions {
    rows: Vec<Condition>,
    used: usize,
}

impl Conditions {
    fn clear(&mut self) {
        self.used = 0;
    }

    /// A new condition with bound `bound` relaxed by `slack`; returns its a (n entries,
    /// zeroed) to fill.
    fn push(&mut self, n: usize, bound: f64, slack: Slack) -> &mut [f64] {
        if self.used == self.rows.len() {
            self.rows.push(Condition {
                a: vec![0.0; n],
                bound: 0.0,
                slack,
            });
        }
        let c = &mut self.rows[self.used];
        self.used += 1;
        c.bound = bound;
        c.slack = slack;
        c.a.fill(0.0);
        &mut c.a
    }

    fn active(&self) -> &[Condition] {
        &self.rows[..self.used]
    }
}

/// The CBF safety filter on the shared PID.
pub struct CbfFilter {
    tracks: Vec<Option<ObstacleTrack>>,
    pid: TaskPid,
    cbf: CbfParams,
    data: RobotData<f64>,
    minv: DMatrix<f64>,
    minv_b: DVector<f64>,
    gradient: DVector<f64>,
    conditions: Conditions,
    filtered: DVector<f64>,
    relaxed_ticks: u64,
    last_relaxed: bool,
    last_slack: f64,
}

impl CbfFilter {
    /// The filter `cbf` on the PID of `params` for `slave`, with the default safety layer.
    pub fn new(
        slave: RobotModel,
        params: ControllerParams,
        cbf: CbfParams,
    ) -> Result<Self, ParamError> {
        let safety = SafetyParams::for_model(&slave, &params);
        Self::with_safety(slave, params, cbf, safety)
    }

    /// [`CbfFilter::new`] with the given safety layer (its joint-limit guard acts on the QP's
    /// torque).
    pub fn with_safety(
        slave: RobotModel,
        params: ControllerParams,
        cbf: CbfParams,
        safety: SafetyParams,
    ) -> Result<Self, ParamError> {
        cbf.validate()?;
        let n = slave.dof();
        Ok(Self {
            tracks: vec![None; telesync_core::control::MAX_OBSTACLES],
            data: RobotData::new(&slave),
            pid: TaskPid::with_safety(slave, params, safety)?,
            cbf,
            minv: DMatrix::zeros(n, n),
            minv_b: DVector::zeros(n),
            gradient: DVector::zeros(n),
            conditions: Conditions::default(),
            filtered: DVector::zeros(n),
            relaxed_ticks: 0,
            last_relaxed: false,
            last_slack: 0.0,
        })
    }

    pub fn cbf(&self) -> &CbfParams {
        &self.cbf
    }

    /// Ticks whose constraints had to be relaxed (or whose QP failed) since the last reset.
    pub fn relaxed_ticks(&self) -> u64 {
        self.relaxed_ticks
    }

    /// Whether the last step was relaxed, and its slack δ.
    pub fn last_relaxation(&self) -> (bool, f64) {
        (self.last_relaxed, self.last_slack)
    }

    /// M, M⁻¹ and M⁻¹ b at the measured state, then every barrier condition.
    fn build_conditions(&mut self, input: &ControlInput) -> Result<(), StepError> {
        let model = self.pid.model();
        let params = self.pid.params();
        let n = model.dof();
        let (k1, k0) = (2.0 * self.cbf.lambda, self.cbf.lambda * self.cbf.lambda);
        forward_kinematics(model, &mut self.data, input.q);
        self.filtered.fill(0.0);
        forward_dynamics_at_kinematics(
            model,
            &mut self.data,
            input.q,
            input.v,
            self.filtered.as_slice(),
        )?;
        // data.qdd = −M⁻¹ b, data.tau = b.
        self.minv_b.copy_from(&self.data.qdd);
        self.minv_b.neg_mut();
        self.minv.fill_with_identity();
        cholesky::solve_columns_in_place(&self.data.mass_cholesky, &mut self.minv);
        self.conditions.clear();
        for (k, o) in self.pid.obstacles().iter().enumerate() {
            match &mut self.tracks[k] {
                Some(track) if self.cbf.estimate_velocity && o.stamp >= track.newest_stamp() => {
                    track.push(
                        o.stamp,
                        o.position,
                        self.cbf.velocity_window,
                        self.cbf.max_obstacle_speed,
                    )
                }
                slot => *slot = Some(ObstacleTrack::new(o.stamp, o.position)),
            }
        }
        for i in 0..n {
            for (k, o) in self.pid.obstacles().iter().enumerate() {
                let track = self.tracks[k].as_ref().expect("tracked above");
                let age = (input.time - o.stamp).max(0.0);
                let centre = o.position + track.velocity * age;
                let doubt = self.cbf.prediction_doubt * track.velocity.norm() * age;
                let margin = o.radius + params.link_radius + self.cbf.buffer + doubt;
                let obstacle = MovingObstacle {
                    centre,
                    velocity: track.velocity,
                    margin,
                };
                let Some(rates) = distance_barrier(
                    model,
                    &self.data,
                    i,
                    &obstacle,
                    input.v,
                    self.gradient.as_mut_slice(),
                ) else {
                    continue;
                };
                let (h, h_dot) = (rates.h, rates.h_dot);
                let g_minv_b = self.gradient.dot(&self.minv_b);
                let bound = g_minv_b - rates.drift - k1 * h_dot - k0 * h;
                let row = self.conditions.push(n, bound, Slack::Obstacle);
                for (c, slot) in row.iter_mut().enumerate() {
                    *slot = (0..n).map(|j| self.gradient[j] * self.minv[(j, c)]).sum();
                }
            }
        }
        for i in 0..n {
            let centre = params.joint_center[i];
            let half = params.joint_limit[i] - self.cbf.joint_margin;
            let h_upper = centre + half - input.q[i];
            let h_lower = input.q[i] - (centre - half);
            let minv_b_i = self.minv_b[i];
            let v = input.v[i];
            // Upper: −(M⁻¹τ)_i ≥ −(M⁻¹b)_i + k₁ q̇_i − k₀ h.
            let row = self
                .conditions
                .push(n, -minv_b_i + k1 * v - k0 * h_upper, Slack::Joint);
            for c in 0..n {
                row[c] = -self.minv[(i, c)];
            }
            // Lower: (M⁻¹τ)_i ≥ (M⁻¹b)_i − k₁ q̇_i − k₀ h.
            let row = self
                .conditions
                .push(n, minv_b_i - k1 * v - k0 * h_lower, Slack::Joint);
            for c in 0..n {
                row[c] = self.minv[(i, c)];
            }
            // The joint's velocity limit v̄ (first order): ḣ + λ h ≥ 0 on h = v̄ ∓ q̇_i.
            let limit = model.joints[i].limits.velocity;
            if self.cbf.velocity_limits && limit.is_finite() {
                let lambda = self.cbf.lambda;
                let row = self
                    .conditions
                    .push(n, -minv_b_i - lambda * (limit - v), Slack::Joint);
                for c in 0..n {
                    row[c] = -self.minv[(i, c)];
                }
                let row = self
                    .conditions
                    .push(n, minv_b_i - lambda * (limit + v), Slack::Joint);
                for c in 0..n {
                    row[c] = self.minv[(i, c)];
                }
            }
        }
        if self.cbf.guard_envelope && self.pid.safety().limit_guard.enabled {
            for i in 0..n {
                self.push_guard_envelope(i, input);
            }
        }
        Ok(())
    }

    /// The conditions under which the joint-limit guard leaves joint `i` alone at the next
    /// tick's torque: with q̈ = M⁻¹(τ − b) held over the period T, the speed one period on,
    /// u⁺ = u + T q̈ towards each inner line, stays below the braking parabola √(2 a d) and
    /// below the speed limit v̄, each less its blending band (and `envelope_margin` of it):
    ///
    ///   ±(q̇_i + T q̈_i) ≤ √(2 a_i d_±) − (1 + m) w_i,   ±(q̇_i + T q̈_i) ≤ v̄_i − (1 + m) w_v,i,
    ///
    /// w_i = a_i T_w, w_v,i = min(w_i, v̄_i/2), d_± the distance to the line c_i ± (q*_i − δ).
    /// Each is affine in τ (a discrete-time barrier of relative degree one on the speed).
    fn push_guard_envelope(&mut self, i: usize, input: &ControlInput) {
        let n = self.minv_b.len();
        let guard = &self.pid.safety().limit_guard;
        let params = self.pid.params();
        let period = params.period;
        let a = guard.deceleration[i];
        let band = a * guard.band;
        let spare = 1.0 + self.cbf.envelope_margin;
        let x = input.q[i] - params.joint_center[i];
        let reach = params.joint_limit[i] - guard.margin;
        let speed_limit = guard.speed_limit[i];
        let speed_band = band.min(0.5 * speed_limit);
        let v = input.v[i];
        let minv_b_i = self.minv_b[i];
        for sign in [1.0, -1.0] {
            // Towards the upper line (sign +1) or the lower one (−1): u = sign q̇.
            let distance = reach - sign * x;
            let parabola = (2.0 * a * distance.max(0.0)).sqrt() - spare * band;
            let mut allowed = parabola;
            if speed_limit.is_finite() {
                allowed = allowed.min(speed_limit - spare * speed_band);
            }
            // sign q̈ ≤ (allowed − sign q̇)/T, q̈ = M⁻¹τ − M⁻¹b:
            // −sign (M⁻¹τ)_i ≥ −sign (M⁻¹b)_i − (allowed − sign q̇)/T.
            let bound = -sign * minv_b_i - (allowed - sign * v) / period;
            let row = self.conditions.push(n, bound, Slack::Joint);
            for c in 0..n {
                row[c] = -sign * self.minv[(i, c)];
            }
        }
    }

    /// Whether τ_task cut to the effort limits meets every condition: it is then the QP's
    /// solution (the closest torque of the box, inside the other constraints too), and is taken
    /// into `filtered` without calling the solver.
    fn nominal_is_safe(&mut self) -> bool {
        for j in 0..self.filtered.len() {
            let (lo, hi) = self.pid.command_range(j);
            self.filtered[j] = self.pid.torque[j].clamp(lo, hi);
        }
        self.conditions.active().iter().all(|c| {
            c.a.iter()
                .zip(self.filtered.iter())
                .map(|(a, t)| a * t)
                .sum::<f64>()
                >= c.bound
        })
    }

    /// Solves the QP around τ_task (in the PID's torque); returns the larger of the two slacks,
    /// or None if the solver did not converge.
    fn solve(&mut self) -> Option<f64> {
        let n = self.minv_b.len();
        let nominal = &self.pid.torque;
        // Variables (τ, δ_obstacle, δ_joint). Rows: the conditions (−a τ − δ ≤ −bound), δ ≥ 0,
        // then the finite effort limits.
        let columns = n + 2;
        let slack_column = |s: Slack| match s {
            Slack::Obstacle => n,
            Slack::Joint => n + 1,
        };
        let mut dense: Vec<Vec<f64>> = Vec::with_capacity(self.conditions.used + 2 + 2 * n);
        let mut rhs = Vec::with_capacity(self.conditions.used + 2 + 2 * n);
        for c in self.conditions.active() {
            let mut row: Vec<f64> = c.a.iter().map(|x| -x).collect();
            row.extend([0.0, 0.0]);
            row[slack_column(c.slack)] = -1.0;
            dense.push(row);
            rhs.push(-c.bound);
        }
        for k in [n, n + 1] {
            let mut slack_row = vec![0.0; columns];
            slack_row[k] = -1.0;
            dense.push(slack_row);
            rhs.push(0.0);
        }
        for j in 0..n {
            let (lo, hi) = self.pid.command_range(j);
            for (sign, limit) in [(1.0, hi), (-1.0, -lo)] {
                if limit.is_finite() {
                    let mut row = vec![0.0; columns];
                    row[j] = sign;
                    dense.push(row);
                    rhs.push(limit);
                }
            }
        }
        let factor = self.cbf.joint_slack_factor;
        let mut p_diag = vec![1.0; columns];
        p_diag[n] = self.cbf.slack_weight;
        p_diag[n + 1] = factor * self.cbf.slack_weight;
        let p = CscMatrix::new(
            columns,
            columns,
            (0..=columns).collect(),
            (0..columns).collect(),
            p_diag,
        );
        let mut q: Vec<f64> = nominal.iter().map(|t| -t).collect();
        q.extend([self.cbf.slack_linear, factor * self.cbf.slack_linear]);
        let a = CscMatrix::from(&dense);
        let cones = [NonnegativeConeT(rhs.len())];
        let settings = DefaultSettings {
            verbose: false,
            max_iter: 50,
            presolve_enable: false,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p, &q, &a, &rhs, &cones, settings).ok()?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let x = &solver.solution.x;
                if x.iter().any(|v| !v.is_finite()) {
                    return None;
                }
                for j in 0..n {
                    self.filtered[j] = x[j];
                }
                Some(x[n].max(0.0).max(x[n + 1]))
            }
            _ => None,
        }
    }
}

impl TaskPidMethod for CbfFilter {
    fn name(&self) -> &'static str {
        "cbf"
    }

    fn pid(&self) -> &TaskPid {
        &self.pid
    }

    fn pid_mut(&mut self) -> &mut TaskPid {
        &mut self.pid
    }

    /// The QP's torque (τ_task, if it meets every condition; the PID's torque if the solver
    /// fails, the tick then counted as relaxed).
    fn command(&mut self, input: &ControlInput, _tracking: &Tracking) -> Result<(), StepError> {
        self.build_conditions(input)?;
        let safe = self.nominal_is_safe();
        let solved = if safe { Some(0.0) } else { self.solve() };
        if !safe && self.cbf.hold_integral {
            self.pid.hold_integral();
        }
        let (relaxed, slack) = match solved {
            Some(slack) => (slack > self.cbf.slack_tolerance, slack),
            None => {
                self.filtered.copy_from(&self.pid.torque);
                (true, f64::NAN)
            }
        };
        self.pid.command.copy_from(&self.filtered);
        self.last_relaxed = relaxed;
        self.last_slack = slack;
        Ok(())
    }

    /// The report's `tau_o` is the filter's correction τ_CBF − sat(τ_task): what the QP changed
    /// in the torque the PID would have sent, the effort cut of τ_task (every method's) left out.
    fn committed(&mut self) {
        for j in 0..self.filtered.len() {
            let (lo, hi) = self.pid.command_range(j);
            let nominal = self.pid.torque[j].clamp(lo, hi);
            let correction = self.pid.command[j] - nominal;
            self.pid.report_mut().tau_o[j] = correction;
        }
        self.pid.report_mut().constraints_relaxed = self.last_relaxed;
        self.relaxed_ticks += self.last_relaxed as u64;
    }

    fn reset_method(&mut self) {
        self.tracks.fill(None);
        self.relaxed_ticks = 0;
    }
}
