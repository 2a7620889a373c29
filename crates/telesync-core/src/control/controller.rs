//! The paper's controller: parameters, state and workspaces, and its allocation-free step.
//!
//! One time base: every integrator of the step (the PID integral q_I, the sensitivities S and
//! the gradient flow of τ_O) advances over the same interval h, the measured time since the
//! previous tick, capped at [`super::MAX_STEP_PERIODS`] nominal periods so that a stalled loop
//! does not take one huge explicit step of τ_O. The first tick integrates over one nominal period (q_I
//! starts at the first error, so only S and τ_O move).
//!
//! Safety, on top of the paper's law ([`SafetyParams`]): the gradient flow is projected onto the
//! box |τ_O,i| ≤ τ_O,max,i, the [`super::DivergenceMonitor`] resets the optimal term when S or
//! τ_O run away, and the [`super::LimitGuardParams`] guard brakes each joint before its limit
//! whatever the law asks. The step reports what acted in [`StepReport::status`].

use nalgebra::DVector;

use super::closed_loop::{AtDynamics, AtKinematics};
use super::control_law::OperatingPoint;
use super::guard::{GuardAction, LimitGuard};
use super::monitor::{DivergenceMonitor, Observation, ResetReason, StepStatus};
use super::objective::objective_terms;
use super::{
    segment_distance, ClosedLoop, ControlInput, ControllerParams, ObstacleObservation, ParamError,
    SafetyParams, SensitivityIntegrator, SensitivityScheme, SlaveController, StepError, StepReport,
    DERIVATIVE_CHUNK, MAX_OBSTACLES,
};
use crate::kinematics::{lift_kinematics, Lift};
use crate::scalar::{column_seed, derivative, seeded, Dual};
use crate::{RobotData, RobotModel};

/// The controller's internal state apart from S: the PID integral and the optimal term.
#[derive(Debug, Clone)]
pub struct ControllerState {
    /// The PID's error integral q_I = ∫ e dt (m entries, m·s).
    pub error_integral: DVector<f64>,
    /// The optimal term τ_O (n, N·m).
    pub tau_o: DVector<f64>,
    /// Error and time of the previous tick, for the trapezoidal integral (m, s).
    pub previous_error: Option<([f64; 3], f64)>,
    /// Ticks taken.
    pub ticks: u64,
}

impl ControllerState {
    /// The closed loop's operating point at this state and `input`'s readings and target.
    fn operating_point<'a>(&'a self, input: &'a ControlInput) -> OperatingPoint<'a> {
        OperatingPoint {
            target: &input.target,
            q: input.q,
            v: input.v,
            error_integral: self.error_integral.as_slice(),
            tau_o: self.tau_o.as_slice(),
        }
    }
}

/// The paper's synchronization controller for one slave and one master.
pub struct Controller {
    closed_loop: ClosedLoop,
    state: ControllerState,
    sensitivity: SensitivityIntegrator,
    dual: RobotData<Dual<DERIVATIVE_CHUNK>>,
    dual_q: Vec<Dual<DERIVATIVE_CHUNK>>,
    obstacles: Vec<ObstacleObservation>,
    report: StepReport,
    /// q_I before this tick's update (its m entries), restored on error.
    saved_integral: [f64; 3],
    safety: SafetyParams,
    guard: LimitGuard,
    monitor: DivergenceMonitor,
}

/// What [`Controller::optimize`] did to the optimal term in one step.
#[derive(Debug, Clone, Copy, Default)]
struct Optimized {
    /// Whether S was scaled back to the sensitivity limit.
    clamped: bool,
    /// Joints whose τ_O the box held at its bound.
    at_bound: usize,
    /// Why the monitor reset the optimal term, if it did.
    reset: Option<ResetReason>,
    /// Whether the optimal term was held off after an earlier reset.
    held: bool,
    /// The largest |S| entry, where it is known and S has not changed since.
    largest_sensitivity: Option<f64>,
}

/// Lanes of [`largest_and_finite`]: independent accumulators, each a branch-free update that
/// the compiler packs into vector instructions.
const LANES: usize = 4;

/// The largest |x| over `x` (NaN entries skipped, 0 for none) and whether every entry is
/// finite, in one pass: [`SensitivityIntegrator::max_abs`] and
/// [`SensitivityIntegrator::is_finite`] of S together, with their values. The maximum of a set
/// does not depend on the order it is taken in (the |x| are never −0); x · 0 is ±0 for a finite
/// x and NaN for ±∞ and NaN, so a sum of such terms is 0 exactly when every entry is finite.
fn largest_and_finite(x: &[f64]) -> (f64, bool) {
    // `if a > max { a } else { max }` skips a NaN `a`.
    let greater = |max: f64, a: f64| if a > max { a } else { max };
    let (mut largest, mut zeros) = ([0.0; LANES], [0.0; LANES]);
    let chunks = x.chunks_exact(LANES);
    let rest = chunks.remainder();
    for chunk in chunks {
        for ((max, zero), s) in largest.iter_mut().zip(&mut zeros).zip(chunk) {
            *max = greater(*max, s.abs());
            *zero += s * 0.0;
        }
    }
    let mut max = largest.into_iter().fold(0.0, greater);
    let mut zero = zeros.iter().sum::<f64>();
    for s in rest {
        max = greater(max, s.abs());
        zero += s * 0.0;
    }
    (max, zero == 0.0)
}

impl Controller {
    /// A controller for `slave`, with S(0) = 0, τ_O(0) = 0, q_I(0) = 0, and the default safety
    /// settings of [`SafetyParams::for_model`].
    pub fn new(slave: RobotModel, params: ControllerParams) -> Result<Self, ParamError> {
        let safety = SafetyParams::for_model(&slave, &params);
        Self::with_safety(slave, params, safety)
    }

    /// [`Controller::new`] with the given safety settings (validated against `slave`).
    pub fn with_safety(
        slave: RobotModel,
        params: ControllerParams,
        safety: SafetyParams,
    ) -> Result<Self, ParamError> {
        params.validate(slave.dof())?;
        safety.validate(&slave, &params)?;
        let n = slave.dof();
        let m = params.task_dim();
        let dual = RobotData::new(&slave);
        let guard = LimitGuard::new(&slave, safety.limit_guard.clone());
        let closed_loop = ClosedLoop::new(slave, params)?;
        Ok(Self {
            closed_loop,
            state: ControllerState {
                error_integral: DVector::zeros(m),
                tau_o: DVector::zeros(n),
                previous_error: None,
                ticks: 0,
            },
            sensitivity: SensitivityIntegrator::new(n, m),
            dual,
            dual_q: vec![Dual::constant(0.0); n],
            obstacles: Vec::with_capacity(MAX_OBSTACLES),
            report: StepReport::new(n),
            saved_integral: [0.0; 3],
            safety,
            guard,
            monitor: DivergenceMonitor::default(),
        })
    }

    /// The safety settings: the box on τ_O, the limit guard, the monitor.
    pub fn safety(&self) -> &SafetyParams {
        &self.safety
    }

    pub fn params(&self) -> &ControllerParams {
        self.closed_loop.params()
    }

    pub fn model(&self) -> &RobotModel {
        self.closed_loop.model()
    }

    pub fn state(&self) -> &ControllerState {
        &self.state
    }

    /// The sensitivities S ((2n + m) × n).
    pub fn sensitivities(&self) -> &nalgebra::DMatrix<f64> {
        &self.sensitivity.s
    }

    /// ∇_τO I_a by a pass along S_q, then the implicit-trapezoid step of S; returns I_a.
    fn trapezoid_step(
        &mut self,
        input: &ControlInput,
        h: f64,
        dynamics: AtDynamics,
    ) -> Result<f64, StepError> {
        let n = input.q.len();
        let mut objective = 0.0;
        for start in (0..n).step_by(DERIVATIVE_CHUNK) {
            let width = DERIVATIVE_CHUNK.min(n - start);
            for i in 0..n {
                let eps = column_seed(&self.sensitivity.s, i, start, width);
                self.dual_q[i] = seeded(input.q[i], eps);
            }
            let s = &self.sensitivity.s;
            lift_kinematics(
                self.closed_loop.model(),
                self.closed_loop.data(),
                |k, i| if k < width { s[(i, start + k)] } else { 0.0 },
                Lift::Points,
                &mut self.dual,
            );
            let params = self.closed_loop.params();
            let value = objective_terms(
                params,
                &self.dual,
                &self.dual_q,
                &input.target.position,
                &self.obstacles,
            )
            .total();
            objective = value.re;
            for d in 0..width {
                self.report.gradient[start + d] = derivative(&value, d);
            }
        }
        let point = self.state.operating_point(input);
        let lin = self.closed_loop.linearization(dynamics, &point);
        self.sensitivity
            .step_trapezoid(lin, h)
            .map_err(StepError::SingularSensitivityStep)?;
        Ok(objective)
    }

    /// One pass along S for Ṡ and ∇_τO I_a, then the implicit–explicit step of S; returns I_a.
    fn imex_step(
        &mut self,
        input: &ControlInput,
        h: f64,
        dynamics: AtDynamics,
    ) -> Result<f64, StepError> {
        let point = self.state.operating_point(input);
        let rates = self.closed_loop.sensitivity_rates(
            dynamics,
            &point,
            &self.sensitivity.s,
            &self.obstacles,
        );
        self.report.gradient.copy_from(&rates.gradient);
        self.sensitivity
            .step_implicit_explicit(&(&rates.stiff).into(), &rates.rate_v, h)
            .map_err(StepError::SingularSensitivityStep)?;
        Ok(rates.objective)
    }

    /// Switches the optimal term on or off at run time (an operator granting or withdrawing the
    /// slave's autonomy). Switching it on starts the sensitivities from S = 0; switching it off
    /// sets τ_O to zero, as in the PID-only baseline.
    pub fn set_optimal_term(&mut self, on: bool) {
        let params = self.closed_loop.params_mut();
        if params.optimal_term != on {
            params.optimal_term = on;
            self.sensitivity.reset();
            self.monitor.restart();
            self.state.tau_o.fill(0.0);
        }
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        self.state.error_integral.fill(0.0);
        self.state.tau_o.fill(0.0);
        self.state.previous_error = None;
        self.state.ticks = 0;
        self.sensitivity.reset();
        self.monitor = DivergenceMonitor::default();
    }

    /// Keeps the finite observations, at most [`MAX_OBSTACLES`]; returns (rejected, oldest age).
    fn select_obstacles(
        &mut self,
        time: f64,
        observations: &[ObstacleObservation],
    ) -> (usize, f64) {
        super::obstacle::select_usable(time, observations, &mut self.obstacles)
    }

    /// Checks the readings and the target; returns the step interval h (s).
    fn check_input(&self, input: &ControlInput) -> Result<f64, StepError> {
        let params = self.closed_loop.params();
        let previous = self.state.previous_error.map(|(_, t)| t);
        input.check(
            self.model().dof(),
            params.task_dim(),
            params.period,
            previous,
        )
    }

    /// Tool position and error on the task axes at the kinematics of `input.q`; updates q_I by
    /// the trapezoid over `h`.
    fn track(&mut self, input: &ControlInput, h: f64) -> ([f64; 3], [f64; 3], AtKinematics) {
        let kinematics = self.closed_loop.kinematics(input.q);
        let (params, data) = (self.closed_loop.params(), self.closed_loop.data());
        let mut error = [0.0; 3];
        let mut tool = [0.0; 3];
        let task = tool.iter_mut().zip(&mut error).zip(&input.target.position);
        for (((tool, error), target), &axis) in task.zip(&params.task_axes) {
            *tool = data.tool_position[axis];
            *error = target - *tool;
        }
        let q_i = self.state.error_integral.as_mut_slice();
        for (saved, q_i) in self.saved_integral.iter_mut().zip(&*q_i) {
            *saved = *q_i;
        }
        if let Some((previous, _)) = self.state.previous_error {
            for ((q_i, previous), error) in q_i.iter_mut().zip(&previous).zip(&error) {
                *q_i += 0.5 * h * (previous + error);
            }
        }
        (tool, error, kinematics)
    }

    /// q_I back to its value before [`Controller::track`]'s update.
    fn restore_integral(&mut self) {
        let q_i = self.state.error_integral.as_mut_slice();
        for (q_i, saved) in q_i.iter_mut().zip(&self.saved_integral) {
            *q_i = *saved;
        }
    }

    /// τ = Jᵀ F + τ_O (+ G), cut to the effort limits, then through the limit guard, into the
    /// report; returns the numbers of saturated and of guarded joints, and the closed loop's
    /// forward dynamics at the measured (q, q̇) under τ_c (M, its Cholesky factor, N and q̈)
    /// where the guard or the optimal term needs them: computed once a tick, the guard reads M,
    /// the factor and N (q̈_c under the cut torque is one more solve), and the pass along S or
    /// the linearization continues from them.
    fn torque(
        &mut self,
        input: &ControlInput,
        kinematics: AtKinematics,
    ) -> Result<(usize, GuardAction, Option<AtDynamics>), StepError> {
        let point = self.state.operating_point(input);
        let torque = self.closed_loop.control_torque(kinematics, &point);
        let mut saturated = 0;
        let efforts = self.closed_loop.model().effort_limits();
        let torques = self.closed_loop.torque.as_slice().iter().zip(efforts);
        let tau = self.report.tau.as_mut_slice().iter_mut();
        for (j, (out, (&t, effort))) in tau.zip(torques).enumerate() {
            if !t.is_finite() {
                return Err(StepError::NonFiniteTorque { index: j });
            }
            *out = if t.abs() > effort {
                saturated += 1;
                t.signum() * effort
            } else {
                t
            };
        }
        // M, its factor and N at the measured (q, q̇), once for the guard and the pass along S.
        let dynamics = if self.guard.params.enabled || self.closed_loop.params().optimal_term {
            let point = self.state.operating_point(input);
            Some(self.closed_loop.dynamics(torque, &point)?)
        } else {
            None
        };
        let guarded = self.guard.apply_at_dynamics(
            self.closed_loop.model(),
            self.closed_loop.params(),
            input.q,
            input.v,
            self.closed_loop.data(),
            self.closed_loop.torque.as_slice(),
            self.report.tau.as_mut_slice(),
        );
        if let Some(j) = self
            .report
            .tau
            .as_slice()
            .iter()
            .position(|t| !t.is_finite())
        {
            return Err(StepError::NonFiniteTorque { index: j });
        }
        self.report.tau_o.copy_from(&self.state.tau_o);
        Ok((saturated, guarded, dynamics))
    }

    /// With the optimal term on: ∇_τO I_a along S, the sensitivity step and the gradient flow
    /// τ_O ← P(τ_O − h Γ ∇) over `h`, P the projection onto the box |τ_O,i| ≤ τ_O,max,i; then the
    /// divergence monitor, from the closed loop's `dynamics` at this tick's state (there with
    /// the optimal term on). Returns I_a and what happened to the optimal term.
    fn optimize(
        &mut self,
        input: &ControlInput,
        h: f64,
        dynamics: Option<AtDynamics>,
    ) -> Result<(f64, Optimized), StepError> {
        let held = self.closed_loop.params().optimal_term && self.monitor.holding(h);
        let flowing = dynamics.filter(|_| self.closed_loop.params().optimal_term && !held);
        let Some(dynamics) = flowing else {
            // No flow this tick: the report's gradient says so rather than repeating the last.
            self.report.gradient.fill(0.0);
            let params = self.closed_loop.params();
            let data = self.closed_loop.data();
            let terms = objective_terms(
                params,
                data,
                input.q,
                &input.target.position,
                &self.obstacles,
            );
            let optimized = Optimized {
                held,
                ..Optimized::default()
            };
            return Ok((terms.total(), optimized));
        };
        let objective = match self.closed_loop.params().sensitivity_scheme {
            SensitivityScheme::ImplicitTrapezoid => self.trapezoid_step(input, h, dynamics)?,
            SensitivityScheme::ImplicitExplicit => self.imex_step(input, h, dynamics)?,
        };
        let params = self.closed_loop.params();
        let (largest, s_finite) = largest_and_finite(self.sensitivity.s.as_slice());
        let finite = self
            .report
            .gradient
            .as_slice()
            .iter()
            .all(|g| g.is_finite())
            && s_finite
            && objective.is_finite();
        // SensitivityIntegrator::clamp, with the largest entry found above.
        let clamped = finite && largest > params.sensitivity_limit;
        if clamped {
            self.sensitivity.scale(params.sensitivity_limit / largest);
        }
        let mut at_bound = 0;
        if finite {
            let tau_o = self.state.tau_o.as_mut_slice();
            let bounds = self.safety.tau_o_limit.iter().zip(&params.gamma);
            let flow = bounds.zip(self.report.gradient.as_slice());
            for (tau_o_j, ((&bound, &gamma), &gradient)) in tau_o.iter_mut().zip(flow) {
                let flowed = *tau_o_j - h * gamma * gradient;
                *tau_o_j = flowed.clamp(-bound, bound);
                if flowed.abs() >= bound {
                    at_bound += 1;
                }
            }
        }
        let observation = Observation {
            interval: h,
            clamped,
            pinned: at_bound > 0,
            objective,
            finite,
        };
        let reset = self.monitor.observe(&self.safety.monitor, observation);
        if reset.is_some() {
            self.sensitivity.reset();
            self.state.tau_o.fill(0.0);
        }
        let unchanged = !clamped && reset.is_none();
        Ok((
            objective,
            Optimized {
                clamped,
                at_bound,
                reset,
                held: false,
                largest_sensitivity: unchanged.then_some(largest),
            },
        ))
    }

    /// Clearance of each link to the nearest obstacle into the report; returns whether some
    /// joint is at or beyond its barrier limit q*.
    fn clearances_and_limits(&mut self, q: &[f64]) -> bool {
        let params = self.closed_loop.params();
        let data = self.closed_loop.data();
        let links = data.link_start.iter().zip(&data.link_end);
        for (clearance, (start, end)) in self.report.clearance.as_mut_slice().iter_mut().zip(links)
        {
            let mut c = f64::INFINITY;
            for o in &self.obstacles {
                let d = segment_distance(&o.position, start, end);
                c = c.min(d - o.radius - params.link_radius);
            }
            *clearance = c;
        }
        let limits = params.joint_center.iter().zip(&params.joint_limit);
        q.iter()
            .zip(limits)
            .any(|(q, (center, limit))| (q - center).abs() >= *limit)
    }

    /// One control tick: reads the slave's joint state, its target and the obstacles, returns
    /// the torques.
    ///
    /// Order: the error on the task axes and the trapezoidal update of q_I; τ = Jᵀ F + τ_O; the
    /// closed loop's forward dynamics at the measured state (M, its factor, N, q̈), which the
    /// joint-limit guard and the sensitivities share; then, with the optimal term on, ∇_τO I_a = (∂I_a/∂ξ) S at the current S, the sensitivity
    /// step of the chosen [`SensitivityScheme`] with A and B at the measured state, and
    /// τ_O ← τ_O − h Γ ∇ (explicit Euler), all over the one interval h of the module doc.
    /// Torques are cut to the effort limits. On any error the state is left unchanged and no
    /// torque is returned.
    pub fn step(&mut self, input: &ControlInput) -> Result<&StepReport, StepError> {
        let h = self.check_input(input)?;
        let (rejected, oldest) = self.select_obstacles(input.time, input.obstacles);
        let (tool, error, kinematics) = self.track(input, h);
        let result = self
            .torque(input, kinematics)
            .and_then(|(saturated, guarded, dynamics)| {
                Ok((saturated, guarded, self.optimize(input, h, dynamics)?))
            });
        let (saturated, guarded, (objective, optimized)) = match result {
            Ok(values) => values,
            Err(e) => {
                // S and τ_O change only once `optimize` can no longer fail.
                self.restore_integral();
                return Err(e);
            }
        };
        if guarded.braking > 0 {
            // Anti-windup: while the guard holds the arm back, the error it causes is not
            // integrated (q_I keeps its value from before this tick).
            self.restore_integral();
        }
        let limit_violation = self.clearances_and_limits(input.q);
        let m = self.closed_loop.params().task_dim();
        self.state.previous_error = Some((error, input.time));
        self.state.ticks += 1;
        let r = &mut self.report;
        r.target = input.target.position;
        r.target_velocity = input.target.velocity;
        r.tool = tool;
        r.error = error;
        r.error_norm = error[..m].iter().map(|e| e * e).sum::<f64>().sqrt();
        r.objective = objective;
        r.saturated_joints = saturated;
        r.limit_violation = limit_violation;
        r.max_abs_sensitivity = optimized
            .largest_sensitivity
            .unwrap_or_else(|| self.sensitivity.max_abs());
        r.sensitivity_clamped = optimized.clamped;
        r.guarded_joints = guarded.braking;
        r.guard_command_scale = guarded.command_scale;
        r.guard_saturated = guarded.saturated;
        r.tau_o_at_bound = optimized.at_bound;
        r.optimal_term_resets = self.monitor.resets;
        r.status = match optimized.reset {
            Some(reason) => StepStatus::OptimalTermReset(reason),
            None if guarded.braking > 0 => StepStatus::LimitGuardActive,
            None if optimized.held => StepStatus::OptimalTermHeld,
            None => StepStatus::Normal,
        };
        r.obstacles_used = self.obstacles.len();
        r.obstacles_rejected = rejected;
        r.oldest_obstacle_age = oldest;
        r.step_interval = h;
        Ok(&self.report)
    }
}

impl SlaveController for Controller {
    fn name(&self) -> &'static str {
        match self.closed_loop.params().obstacle_distance {
            super::ObstacleDistance::LinkEnd => "paper",
            super::ObstacleDistance::ClosestPoint => "closest_point",
        }
    }

    fn model(&self) -> &RobotModel {
        Controller::model(self)
    }

    fn params(&self) -> &ControllerParams {
        Controller::params(self)
    }

    fn step(&mut self, input: &ControlInput) -> Result<&StepReport, StepError> {
        Controller::step(self, input)
    }

    fn reset(&mut self) {
        Controller::reset(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{SensitivityScheme, StepStatus, TaskTarget};
    use crate::robots::paper_slave;
    use nalgebra::Vector3;

    /// The one pass over S gives the largest |S| entry and the finiteness of
    /// [`SensitivityIntegrator::max_abs`] and [`SensitivityIntegrator::is_finite`], bit for bit:
    /// chains of 1 to 8 joints, S of every sign and scale, with a NaN, a ±∞ or both at every
    /// position, and S = 0.
    #[test]
    fn one_pass_over_s_gives_its_largest_entry_and_finiteness() {
        let mut checked = (0, 0);
        for n in 1..=8 {
            for m in 1..=3 {
                let mut integrator = SensitivityIntegrator::new(n, m);
                let len = integrator.s.len();
                let both = |integrator: &SensitivityIntegrator| {
                    let expected = (integrator.max_abs(), integrator.is_finite());
                    let got = largest_and_finite(integrator.s.as_slice());
                    assert_eq!(got.0.to_bits(), expected.0.to_bits(), "n = {n}, m = {m}");
                    assert_eq!(got.1, expected.1, "n = {n}, m = {m}, {}", integrator.s);
                    got.1
                };
                assert!(both(&integrator));
                for k in 0..len {
                    for (i, s) in integrator.s.iter_mut().enumerate() {
                        *s = (1.7 * (i * 7 + k) as f64).sin() * 10f64.powi((i % 5) as i32 - 2);
                    }
                    checked.0 += both(&integrator) as usize;
                    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                        let mut broken = integrator.clone();
                        broken.s.as_mut_slice()[k] = bad;
                        checked.1 += !both(&broken) as usize;
                        broken.s.as_mut_slice()[len - 1 - k] = f64::NAN;
                        checked.1 += !both(&broken) as usize;
                    }
                }
            }
        }
        let entries: usize = (1..=8).map(|n| (3 * n * 2 + 6) * n).sum();
        assert_eq!(checked, (entries, 6 * entries));
    }

    /// A step that fails after the PID integral's update (a torque that overflows at finite
    /// readings) leaves q_I, the previous error and the tick count as they were, so that the
    /// next steps are those of a controller that never saw it, bit for bit; and while the limit
    /// guard brakes, q_I keeps its value from before the tick (anti-windup), which it does not
    /// where the guard is silent.
    #[test]
    fn a_failed_or_guarded_step_leaves_the_error_integral_as_it_was() {
        let params = ControllerParams::paper(3);
        let mut ctrl = Controller::new(paper_slave(), params.clone()).unwrap();
        let mut reference = Controller::new(paper_slave(), params.clone()).unwrap();
        let (q, v) = ([0.3, 0.4, 0.5], [0.2, 0.15, 0.1]);
        // Ticks of the paper's 2 ms period.
        fn input<'a>(k: usize, q: &'a [f64], v: &'a [f64]) -> ControlInput<'a> {
            ControlInput {
                time: k as f64 * 0.002,
                q,
                v,
                target: TaskTarget::still([0.2, -0.3, 0.0]),
                obstacles: &[],
            }
        }
        for k in 0..20 {
            ctrl.step(&input(k, &q, &v)).unwrap();
            reference.step(&input(k, &q, &v)).unwrap();
        }
        let bits = |c: &Controller| {
            let state = c.state();
            let q_i: Vec<u64> = state.error_integral.iter().map(|x| x.to_bits()).collect();
            let previous = state
                .previous_error
                .map(|(e, t)| (e.map(f64::to_bits), t.to_bits()));
            (q_i, previous, state.ticks)
        };
        let before = bits(&ctrl);
        assert!(ctrl.state().error_integral.amax() > 1e-6, "q_I has moved");
        let fast: &[f64] = &[1e308, -1e308, 1e308];
        let error = ctrl.step(&input(20, &q, fast)).unwrap_err();
        assert!(
            matches!(error, StepError::NonFiniteTorque { .. }),
            "{error}"
        );
        assert_eq!(bits(&ctrl), before, "the failed step changed the state");
        for k in 20..40 {
            let (a, b) = (
                ctrl.step(&input(k, &q, &v)).unwrap().clone(),
                reference.step(&input(k, &q, &v)).unwrap(),
            );
            assert_eq!(a.tau, b.tau, "tick {k}");
            assert_eq!(a.gradient, b.gradient, "tick {k}");
        }
        assert_eq!(bits(&ctrl), bits(&reference));
        // The state of `telesync bench`'s guarded line: the guard brakes and q_I is held.
        let guarded: &[f64] = &[0.3, 0.9, 1.1];
        let towards: &[f64] = &[0.05; 3];
        let held = ctrl.state().error_integral.clone();
        let report = ctrl.step(&input(40, guarded, towards)).unwrap();
        assert!(report.guarded_joints > 0, "the guard brakes");
        assert_eq!(ctrl.state().error_integral, held, "anti-windup");
        let silent = reference.step(&input(40, &q, &v)).unwrap();
        assert_eq!(silent.guarded_joints, 0);
        assert_ne!(
            reference.state().error_integral,
            held,
            "q_I moves where the guard is silent"
        );
    }

    /// The controller's torque is its control torque, cut to the effort limits, through a guard
    /// that computes its own forward dynamics at the measured state: sharing the closed loop's
    /// M, factor and N changes nothing, bit for bit, with the optimal term on (both schemes),
    /// off, and held off by the monitor.
    #[test]
    fn the_guard_sharing_the_closed_loops_dynamics_sends_the_torque_of_its_own() {
        let slave = paper_slave();
        let cases = [
            (SensitivityScheme::ImplicitExplicit, true),
            (SensitivityScheme::ImplicitTrapezoid, true),
            (SensitivityScheme::ImplicitExplicit, false),
        ];
        for (scheme, optimal_term) in cases {
            let params = ControllerParams {
                sensitivity_scheme: scheme,
                optimal_term,
                ..ControllerParams::paper(3)
            };
            let mut ctrl = Controller::new(slave.clone(), params.clone()).unwrap();
            let mut reference = LimitGuard::new(&slave, ctrl.safety().limit_guard.clone());
            let obstacles = [ObstacleObservation {
                position: Vector3::new(0.05, -0.2, 0.0),
                radius: 0.02,
                stamp: 0.0,
            }];
            let effort: Vec<f64> = slave.effort_limits().collect();
            let (mut braked, mut silent, mut held) = (0, 0, 0);
            for k in 0..3000 {
                // Swept towards the upper limits, then held still inside them (which the
                // monitor reads as a runaway of the optimal term, and holds it off).
                let s = (k % 1000) as f64 / 400.0;
                let (q, v) = if k % 1000 < 400 {
                    (
                        [0.3 + 2.3 * s, -0.4 + 2.9 * s, 0.5 + 2.0 * s],
                        [1.5, 1.8, 1.2],
                    )
                } else {
                    ([0.3, 0.4, 0.5], [0.0; 3])
                };
                let input = ControlInput {
                    time: (k + 1) as f64 * params.period,
                    q: &q,
                    v: &v,
                    target: TaskTarget::still([0.2, -0.3, 0.0]),
                    obstacles: &obstacles,
                };
                let report = ctrl.step(&input).unwrap().clone();
                let mut expected: Vec<f64> = (0..3)
                    .map(|j| ctrl.closed_loop.torque[j].clamp(-effort[j], effort[j]))
                    .collect();
                let action = reference
                    .apply(&slave, &params, &q, &v, &mut expected)
                    .unwrap();
                assert_eq!(
                    report.tau.as_slice(),
                    &expected[..],
                    "tick {k}, {scheme:?}, optimal term {optimal_term}"
                );
                assert_eq!(report.guarded_joints, action.braking, "tick {k}");
                braked += (action.braking > 0) as usize;
                silent += (action.braking == 0) as usize;
                held += (report.status == StepStatus::OptimalTermHeld) as usize;
            }
            assert!(
                braked > 100 && silent > 100,
                "{scheme:?}: {braked} braked, {silent} not"
            );
            if optimal_term {
                assert!(held > 100 && held < 2900, "{scheme:?}: {held} ticks held");
            }
        }
    }
}
