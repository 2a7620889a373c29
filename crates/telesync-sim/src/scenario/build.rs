//! Building a run from a scenario: each section's values checked against their ranges, the
//! models loaded, and the run's feasibility checked before it starts (every target inside the
//! slave's reach, the start strictly inside the joint limits and clear of every obstacle).

use std::path::Path;

use nalgebra::Vector3;
use telesync_core::control::{segment_distance, ControllerParams, MasterMap, SafetyParams};
use telesync_core::kinematics::forward_kinematics;
use telesync_core::{Kinematics, PantographMaster, RobotData, RobotModel};
use telesync_urdf::{LoadOptions, UrdfError};

use super::bounds::{self, MAX_DURATION_S, MAX_PLANT_STEPS, MAX_SUBSTEPS, MAX_TICKS, PERIOD_S};
use super::error::{Problem, ScenarioError};
use super::schema::{Method, PerJoint, Scenario, CAMERA_MODES};
use super::setup::ExperimentSetup;
use super::source_map::SourceMap;
use super::{ARM7_URDF, SLAVE_PLANAR3_URDF};
use crate::font::HersheyFont;
use crate::obstacle_path::ScriptedObstacle;
use crate::operator::{layout, Operator};

/// Sampling interval of the checks along the run (operator path, obstacle paths) (s).
const CHECK_INTERVAL_S: f64 = 0.01;
/// Fraction of the slave's stretched-out reach a target may ask for: at full stretch the task
/// Jacobian is singular and the PID cannot hold the tool.
const REACH_FRACTION: f64 = 0.98;

impl Scenario {
    /// Checks every value and builds the models, the operator, the obstacles and the controller
    /// parameters. Fails with the file and line of the first bad value.
    pub fn build(&self) -> Result<ExperimentSetup, ScenarioError> {
        let check = Check {
            scenario: self,
            map: SourceMap::new(&self.text),
        };
        let method = check.method()?;
        let ticks = check.timing()?;
        check.plant(ticks)?;
        let slave = check.slave()?;
        let plant_model = check.plant_model(&slave)?;
        let params = check.controller(&slave)?;
        let safety = check.safety(&slave, &params)?;
        check.initial_q(&params)?;
        let operator = check.operator()?;
        check.reach(&slave, &operator, &params)?;
        let obstacles = check.obstacles(&params)?;
        check.start_clear(&slave, &obstacles, params.link_radius)?;
        check.sensors()?;
        Ok(ExperimentSetup {
            name: self.name.clone(),
            method,
            duration: self.duration_s,
            transient: self.transient_s,
            compare_pid_only: self.compare_pid_only,
            slave,
            plant_model,
            slave_q0: self.slave.initial_q.clone(),
            master: operator.master,
            operator,
            params,
            safety,
            obstacles,
            substeps: self.plant.substeps,
            period_jitter: self.controller.period_jitter_s.unwrap_or(0.0),
            encoders: self.encoders.clone(),
            camera: self.camera.clone(),
        })
    }
}

/// The checks of one scenario, with its source map for the lines of errors.
struct Check<'a> {
    scenario: &'a Scenario,
    map: SourceMap<'a>,
}

type Checked<T = ()> = Result<T, ScenarioError>;

impl Check<'_> {
    fn error(&self, key: &str, problem: Problem) -> ScenarioError {
        ScenarioError {
            file: self.scenario.source.clone(),
            line: self.map.line_of(key),
            key: key.to_string(),
            problem,
        }
    }

    /// `value` must be finite and satisfy `ok`; `allowed` says the range in the error.
    fn range(&self, key: &str, value: f64, ok: bool, allowed: &str) -> Checked {
        if value.is_finite() && ok {
            Ok(())
        } else {
            Err(self.error(
                key,
                Problem::OutOfRange {
                    value: format!("{value:?}"),
                    allowed: allowed.to_string(),
                },
            ))
        }
    }

    fn positive(&self, key: &str, value: f64) -> Checked {
        self.range(key, value, value > 0.0, "a finite number > 0")
    }

    fn non_negative(&self, key: &str, value: f64) -> Checked {
        self.range(key, value, value >= 0.0, "a finite number ≥ 0")
    }

    fn infeasible(&self, key: &str, message: String) -> ScenarioError {
        self.error(key, Problem::Infeasible(message))
    }

    fn method(&self) -> Checked<Method> {
        match self.scenario.method {
            m if m.available() => Ok(m),
            other => Err(self.error("method", Problem::Unavailable(other.key()))),
        }
    }

    /// The `[safety]` section over the defaults for `slave`, validated; `None` without one.
    fn safety(
        &self,
        slave: &RobotModel,
        params: &ControllerParams,
    ) -> Checked<Option<SafetyParams>> {
        let Some(section) = &self.scenario.safety else {
            return Ok(None);
        };
        let mut safety = SafetyParams::for_model(slave, params);
        if let Some(limit) = &section.tau_o_limit_nm {
            let key = "safety.tau_o_limit_nm";
            safety.tau_o_limit = self.per_joint(key, limit, slave.dof())?;
            for &x in &safety.tau_o_limit {
                self.positive(key, x)?;
            }
        }
        if let Some(on) = section.limit_guard {
            safety.limit_guard.enabled = on;
        }
        if let Some(margin) = section.limit_guard_margin_rad {
            self.non_negative("safety.limit_guard_margin_rad", margin)?;
            safety.limit_guard.margin = margin;
        }
        if let Some(on) = section.monitor {
            safety.monitor.enabled = on;
        }
        if let Some(holdoff) = section.monitor_holdoff_s {
            self.non_negative("safety.monitor_holdoff_s", holdoff)?;
            safety.monitor.holdoff = holdoff;
        }
        safety
            .validate(slave, params)
            .map_err(|e| self.error(&format!("safety.{}", e.name), Problem::Invalid(e.message)))?;
        Ok(Some(safety))
    }

    /// The controller's model `slave` with the `[plant]` section's model errors: factors in
    /// (0, 10] on each body's mass (and inertia), centre-of-mass offset, joint friction and rotor
    /// inertia; `None` where the section gives none.
    fn plant_model(&self, slave: &RobotModel) -> Checked<Option<RobotModel>> {
        let n = slave.dof();
        let p = &self.scenario.plant;
        let scaled = [
            &p.mass_scale,
            &p.com_scale,
            &p.friction_scale,
            &p.rotor_inertia_scale,
        ];
        if scaled.iter().all(|s| s.is_none()) {
            return Ok(None);
        }
        let factors = |key: &str, value: &Option<PerJoint>| -> Checked<Vec<f64>> {
            let key = format!("plant.{key}");
            let values = match value {
                Some(v) => self.per_joint(&key, v, n)?,
                None => return Ok(vec![1.0; n]),
            };
            for &x in &values {
                self.range(&key, x, x > 0.0 && x <= 10.0, "a factor in (0, 10]")?;
            }
            Ok(values)
        };
        let mass = factors("mass_scale", &p.mass_scale)?;
        let com = factors("com_scale", &p.com_scale)?;
        let friction = factors("friction_scale", &p.friction_scale)?;
        let rotor = factors("rotor_inertia_scale", &p.rotor_inertia_scale)?;
        let mut model = slave.clone();
        for (i, joint) in model.joints.iter_mut().enumerate() {
            joint.body.mass *= mass[i];
            joint.body.inertia *= mass[i];
            joint.body.com *= com[i];
            joint.damping *= friction[i];
            joint.armature *= rotor[i];
        }
        Ok(Some(model))
    }

    /// Duration, transient and period; the number of ticks.
    fn timing(&self) -> Checked<usize> {
        let s = self.scenario;
        let d = s.duration_s;
        self.range(
            "duration_s",
            d,
            d > 0.0 && d <= MAX_DURATION_S,
            &format!("0 < duration_s ≤ {MAX_DURATION_S} s"),
        )?;
        let t = s.transient_s;
        self.range(
            "transient_s",
            t,
            t >= 0.0 && t < d,
            &format!("0 ≤ transient_s < duration_s ({d} s)"),
        )?;
        let p = s.controller.period_s;
        self.range(
            "controller.period_s",
            p,
            (PERIOD_S.0..=PERIOD_S.1).contains(&p),
            &format!("{} s ≤ period_s ≤ {} s", PERIOD_S.0, PERIOD_S.1),
        )?;
        let ticks = bounds::ticks(d, p);
        if ticks < 1.0 {
            return Err(self.infeasible(
                "duration_s",
                format!("{d} s is shorter than one control period ({p} s): the run has no tick"),
            ));
        }
        if ticks > MAX_TICKS as f64 {
            return Err(self.infeasible(
                "duration_s",
                format!("{d} s at {p} s per tick is {ticks} ticks; a run has at most {MAX_TICKS}"),
            ));
        }
        Ok(ticks as usize)
    }

    fn plant(&self, ticks: usize) -> Checked {
        let substeps = self.scenario.plant.substeps;
        if !(1..=MAX_SUBSTEPS).contains(&substeps) {
            return Err(self.error(
                "plant.substeps",
                Problem::OutOfRange {
                    value: substeps.to_string(),
                    allowed: format!("1 ≤ substeps ≤ {MAX_SUBSTEPS}"),
                },
            ));
        }
        if ticks.saturating_mul(substeps) > MAX_PLANT_STEPS {
            return Err(self.infeasible(
                "plant.substeps",
                format!("{substeps} substeps × {ticks} ticks exceed the {MAX_PLANT_STEPS} plant steps a run may take"),
            ));
        }
        Ok(())
    }

    fn slave(&self) -> Checked<RobotModel> {
        let s = &self.scenario.slave;
        for g in s.gravity {
            let allowed = format!(
                "each component finite, within ±{} m/s²",
                bounds::MAX_GRAVITY
            );
            self.range("slave.gravity", g, g.abs() <= bounds::MAX_GRAVITY, &allowed)?;
        }
        let options = LoadOptions {
            base: s.base_link.clone(),
            tool: s.tool_link.clone(),
            gravity: Vector3::from(s.gravity),
        };
        let loaded = match s.urdf.as_str() {
            "builtin:slave_planar3" => telesync_urdf::load_str(
                SLAVE_PLANAR3_URDF,
                Path::new("builtin:slave_planar3"),
                &options,
            ),
            "builtin:arm7" => {
                telesync_urdf::load_str(ARM7_URDF, Path::new("builtin:arm7"), &options)
            }
            path => {
                let base = self.scenario.source.parent().unwrap_or(Path::new("."));
                telesync_urdf::load_file(base.join(path), &options)
            }
        };
        loaded.map_err(|e| {
            let key = match &e {
                UrdfError::MissingLink { role: "tool", .. } => "slave.tool_link",
                UrdfError::MissingLink { role: "base", .. } => "slave.base_link",
                _ => "slave.urdf",
            };
            self.error(key, Problem::Invalid(e.to_string()))
        })
    }

    fn per_joint(&self, key: &str, value: &PerJoint, n: usize) -> Checked<Vec<f64>> {
        value.expand(n).map_err(|given| {
            self.error(
                key,
                Problem::WrongLength {
                    given,
                    expected: format!("1 or one per joint ({n})"),
                },
            )
        })
    }

    /// The controller's parameters: the scenario's values over the paper's defaults.
    fn controller(&self, slave: &RobotModel) -> Checked<ControllerParams> {
        let c = &self.scenario.controller;
        let n = slave.dof();
        let mut p = ControllerParams::paper(n);
        p.task_axes = c.task_axes.clone();
        p.kp = c.kp.clone();
        p.kd = c.kd.clone();
        p.ki = c.ki.clone();
        p.gamma = self.per_joint("controller.gamma", &c.gamma, n)?;
        p.alpha = self.per_joint("controller.alpha", &c.alpha, n)?;
        p.rho = self.per_joint("controller.rho", &c.rho, n)?;
        p.mu = self.per_joint("controller.mu", &c.mu, n)?;
        (p.joint_limit, p.joint_center) = self.joint_limits(slave)?;
        p.barrier_margin = c.barrier_margin_rad;
        p.period = c.period_s;
        p.master_scale = c.master_scale;
        p.master_offset = c.master_offset_m.clone();
        p.master_velocity_filter = c.master_velocity_filter_s;
        p.obstacle_distance = c.obstacle_distance.into();
        p.link_radius = c.link_radius_m;
        p.sensitivity_limit = c.sensitivity_limit;
        p.optimal_term = true;
        p.gravity_compensation = c.gravity_compensation;
        p.sensitivity_scheme = c.sensitivity_scheme.into();
        p.null_space_damping = c.null_space_damping.unwrap_or(0.0);
        p.validate(n).map_err(|e| {
            let key = match e.name {
                "joint_limit" => "joint_limit_rad",
                "joint_center" => "joint_center_rad",
                "master_offset" => "master_offset_m",
                "period" => "period_s",
                "barrier_margin" => "barrier_margin_rad",
                "master_velocity_filter" => "master_velocity_filter_s",
                "link_radius" => "link_radius_m",
                other => other,
            };
            self.error(&format!("controller.{key}"), Problem::Invalid(e.message))
        })?;
        Ok(p)
    }

    /// Half-ranges and centres of the joint-limit barrier (rad): the scenario's if given (centres
    /// 0 when only the half-ranges are), else the URDF's lower and upper limits.
    fn joint_limits(&self, slave: &RobotModel) -> Checked<(Vec<f64>, Vec<f64>)> {
        let c = &self.scenario.controller;
        let n = slave.dof();
        let center = match &c.joint_center_rad {
            Some(v) => Some(self.per_joint("controller.joint_center_rad", v, n)?),
            None => None,
        };
        if let Some(v) = &c.joint_limit_rad {
            let limit = self.per_joint("controller.joint_limit_rad", v, n)?;
            return Ok((limit, center.unwrap_or_else(|| vec![0.0; n])));
        }
        let mut limit = Vec::with_capacity(n);
        for (i, joint) in slave.joints.iter().enumerate() {
            let (lower, upper) = (joint.limits.lower, joint.limits.upper);
            if !(lower.is_finite() && upper.is_finite() && lower < upper) {
                return Err(self.infeasible(
                    "controller.joint_limit_rad",
                    format!("joint {} has no finite range in the URDF ({lower} … {upper}); give joint_limit_rad", i + 1),
                ));
            }
            limit.push(0.5 * (upper - lower));
        }
        let urdf_center = slave
            .joints
            .iter()
            .map(|j| 0.5 * (j.limits.upper + j.limits.lower))
            .collect();
        Ok((limit, center.unwrap_or(urdf_center)))
    }

    /// The slave's initial configuration: one finite value per joint, strictly inside the limits.
    fn initial_q(&self, params: &ControllerParams) -> Checked {
        let q0 = &self.scenario.slave.initial_q;
        let n = params.joint_limit.len();
        if q0.len() != n {
            return Err(self.error(
                "slave.initial_q",
                Problem::WrongLength {
                    given: q0.len(),
                    expected: format!("one per joint ({n})"),
                },
            ));
        }
        for (i, &q) in q0.iter().enumerate() {
            let (c, l) = (params.joint_center[i], params.joint_limit[i]);
            let allowed = format!(
                "joint {} strictly inside its limits {:.4} … {:.4} rad",
                i + 1,
                c - l,
                c + l
            );
            self.range("slave.initial_q", q, (q - c).abs() < l, &allowed)?;
        }
        Ok(())
    }

    /// The master and the operator writing the text.
    fn operator(&self) -> Checked<Operator> {
        let s = self.scenario;
        let master = PantographMaster {
            l2: s.master.l2_m,
            l3: s.master.l3_m,
        };
        self.positive("master.l2_m", master.l2)?;
        self.positive("master.l3_m", master.l3)?;
        for q in s.master.initial_q {
            self.range("master.initial_q", q, true, "finite joint angles (rad)")?;
        }
        let o = &s.operator;
        self.positive("operator.x_height_m", o.x_height_m)?;
        self.positive("operator.approach_s", o.approach_s)?;
        if let Some(w) = o.width_m {
            self.positive("operator.width_m", w)?;
        }
        for x in o.origin_m {
            self.range("operator.origin_m", x, true, "a finite point (m)")?;
        }
        self.non_negative("operator.hold_s", o.hold_s)?;
        let end = o.write_end_s;
        let ok = o.hold_s + o.approach_s < end && end <= s.duration_s;
        self.range(
            "operator.write_end_s",
            end,
            ok,
            "hold_s + approach_s < write_end_s ≤ duration_s",
        )?;
        let font = HersheyFont::script_simplex();
        let path = layout(&font, &o.text, o.x_height_m, o.width_m, o.origin_m)
            .map_err(|m| self.error("operator.text", Problem::Invalid(m)))?;
        let start = master.tool_position(&s.master.initial_q);
        Ok(Operator {
            master,
            start: [start.x, start.y],
            path,
            hold: o.hold_s,
            approach: o.approach_s,
            write_end: o.write_end_s,
        })
    }

    /// Every target along the run must be reachable by the master and inside the slave's reach.
    fn reach(&self, slave: &RobotModel, operator: &Operator, params: &ControllerParams) -> Checked {
        let n = slave.dof();
        let mut data = RobotData::<f64>::new(slave);
        forward_kinematics(slave, &mut data, &vec![0.0; n]);
        let mut reach = 0.0;
        let mut previous = Vector3::zeros();
        for end in &data.link_end {
            reach += (end - previous).norm();
            previous = *end;
        }
        let map = MasterMap::from_params(params);
        let master = &operator.master;
        let ticks = (self.scenario.duration_s / CHECK_INTERVAL_S).ceil() as usize;
        for k in 0..=ticks {
            let t = k as f64 * CHECK_INTERVAL_S;
            let p = operator.position(t);
            let Some(q) = master.inverse_planar(p[0], p[1]) else {
                return Err(self.infeasible("operator.origin_m", format!("the text leaves the master's workspace at t = {t:.2} s (master point {:.3}, {:.3} m)", p[0], p[1])));
            };
            let target = map.target_from_joints(master, &q);
            let distance = target[..map.dim].iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(distance <= REACH_FRACTION * reach) {
                return Err(self.infeasible("operator.origin_m", format!("unreachable target at t = {t:.2} s: {distance:.3} m from the slave's base, its reach is {reach:.3} m")));
            }
        }
        Ok(())
    }

    fn obstacles(&self, params: &ControllerParams) -> Checked<Vec<ScriptedObstacle>> {
        let s = self.scenario;
        let mut obstacles = Vec::with_capacity(s.obstacles.len());
        for (k, ob) in s.obstacles.iter().enumerate() {
            self.positive(&format!("obstacles[{k}].radius_m"), ob.radius_m)?;
            let key = format!("obstacles[{k}].path");
            if ob.path.is_empty() {
                return Err(self.error(
                    &key,
                    Problem::WrongLength {
                        given: 0,
                        expected: "at least one waypoint [t, x, y]".into(),
                    },
                ));
            }
            for (j, w) in ob.path.iter().enumerate() {
                for x in w {
                    self.range(
                        &format!("{key}[{j}]"),
                        *x,
                        true,
                        "finite [t (s), x (m), y (m)]",
                    )?;
                }
                if j > 0 && w[0] <= ob.path[j - 1][0] {
                    let allowed = "waypoint times increasing strictly";
                    return Err(self.error(
                        &format!("{key}[{j}]"),
                        Problem::OutOfRange {
                            value: format!("t = {}", w[0]),
                            allowed: allowed.into(),
                        },
                    ));
                }
            }
            let scripted = ScriptedObstacle {
                radius: ob.radius_m,
                waypoints: ob
                    .path
                    .iter()
                    .map(|w| (w[0], Vector3::new(w[1], w[2], 0.0)))
                    .collect(),
            };
            let (closest, when) =
                scripted.closest_approach(&Vector3::zeros(), s.duration_s, CHECK_INTERVAL_S);
            if closest < ob.radius_m + params.link_radius {
                return Err(self.infeasible(&key, format!(
                    "the obstacle passes over the slave's base at t = {when:.2} s ({closest:.3} m from it): no arm configuration can avoid it"
                )));
            }
            obstacles.push(scripted);
        }
        Ok(obstacles)
    }

    /// No obstacle may overlap the arm at t = 0.
    fn start_clear(
        &self,
        slave: &RobotModel,
        obstacles: &[ScriptedObstacle],
        link_radius: f64,
    ) -> Checked {
        let mut data = RobotData::<f64>::new(slave);
        forward_kinematics(slave, &mut data, &self.scenario.slave.initial_q);
        for (k, obstacle) in obstacles.iter().enumerate() {
            let centre = obstacle.position(0.0);
            for i in 0..slave.dof() {
                let distance = segment_distance(&centre, &data.link_start[i], &data.link_end[i]);
                let clearance = distance - obstacle.radius - link_radius;
                if clearance < 0.0 {
                    return Err(self.infeasible(
                        &format!("obstacles[{k}].path[0]"),
                        format!(
                            "obstacle {} overlaps link {} of the slave at t = 0 (clearance {:.1} mm): move the obstacle or the slave's initial_q",
                            k + 1,
                            i + 1,
                            1e3 * clearance
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Encoders and camera.
    fn sensors(&self) -> Checked {
        let s = self.scenario;
        self.non_negative("encoders.noise_rad", s.encoders.noise_rad)?;
        let cam = &s.camera;
        if !CAMERA_MODES.contains(&cam.mode.as_str()) {
            return Err(self.error(
                "camera.mode",
                Problem::OutOfRange {
                    value: format!("{:?}", cam.mode),
                    allowed: "\"vision\" or \"true_position\"".into(),
                },
            ));
        }
        if !(-1..=255).contains(&cam.threshold) {
            return Err(self.error(
                "camera.threshold",
                Problem::OutOfRange {
                    value: cam.threshold.to_string(),
                    allowed: "0-255, or -1 for Otsu's".into(),
                },
            ));
        }
        if let Some(p) = cam.drop_probability {
            if !(0.0..1.0).contains(&p) {
                return Err(self.error(
                    "camera.drop_probability",
                    Problem::OutOfRange {
                        value: p.to_string(),
                        allowed: "0 ≤ p < 1".into(),
                    },
                ));
            }
        }
        if let Some(j) = s.controller.period_jitter_s {
            let period = s.controller.period_s;
            if !(j.is_finite() && (0.0..0.5 * period).contains(&j)) {
                return Err(self.error(
                    "controller.period_jitter_s",
                    Problem::OutOfRange {
                        value: j.to_string(),
                        allowed: format!("0 ≤ jitter < half the period ({} s)", 0.5 * period),
                    },
                ));
            }
        }
        // The vision crate's bounds (rate, latency, noise, frame size, view, blur).
        cam.config().check().map_err(|e| {
            self.error(
                &format!("camera.{}", e.key),
                Problem::OutOfRange {
                    value: e.value,
                    allowed: e.expected,
                },
            )
        })
    }
}
