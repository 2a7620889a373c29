//! Runs a scenario: plant, sensors, operator and obstacles around the controller, tick by tick.

use std::time::Instant;

use nalgebra::Vector3;
use telesync_core::control::{
    segment_distance, ControlInput, Controller, MasterTarget, ObstacleObservation, SlaveController,
};
use thiserror::Error;

use crate::methods::{self, Method};
use crate::plant::Plant;
use crate::scenario::ExperimentSetup;
use crate::sensors::{Encoders, FrameSchedule, ObstacleCamera, SceneView};
use crate::summary::{RunSummary, SummaryAccumulator};

/// Everything logged at one control tick (n joints, m task axes, k obstacles).
#[derive(Debug, Clone, Copy)]
pub struct TickRecord<'a> {
    /// Time (s).
    pub t: f64,
    /// True joint positions and velocities of the plant (n).
    pub q: &'a [f64],
    pub v: &'a [f64],
    /// Target and tool position on the task axes, and their difference (m).
    pub target: &'a [f64],
    pub tool: &'a [f64],
    pub error: &'a [f64],
    /// Applied torque and its optimal part (n, N·m).
    pub tau: &'a [f64],
    pub tau_o: &'a [f64],
    /// Obstacles as the controller holds them, and their true centres and radii (k).
    pub measured: &'a [ObstacleObservation],
    pub truth: &'a [(Vector3<f64>, f64)],
    /// True clearance of each link to the nearest obstacle (n, m).
    pub clearance: &'a [f64],
    /// I_a at this tick.
    pub objective: f64,
}

/// A run that could not finish.
#[derive(Debug, Error)]
pub enum RunError {
    #[error("the controller could not be built: {0}")]
    Controller(#[from] telesync_core::control::ParamError),
    #[error("{0}")]
    Method(#[from] crate::methods::MethodError),
    #[error("the plant failed at t = {t:.3} s: {source}")]
    Plant {
        t: f64,
        source: telesync_core::ModelError,
    },
    #[error("the camera failed at t = {t:.3} s: {message}")]
    Camera { t: f64, message: String },
    #[error("the log could not be written at t = {t:.3} s: {message}")]
    Log { t: f64, message: String },
}

/// The experiment of one scenario.
#[derive(Debug, Clone)]
pub struct Experiment {
    pub setup: ExperimentSetup,
}

impl Experiment {
    pub fn new(setup: ExperimentSetup) -> Self {
        Self { setup }
    }

    /// Runs the scenario once with the paper's controller, the optimal term on or off, seeing
    /// obstacles through `camera`. `on_tick` receives every tick's record; `progress` the
    /// fraction done (every 1 %).
    pub fn run(
        &self,
        optimal: bool,
        camera: &mut dyn ObstacleCamera,
        on_tick: &mut dyn FnMut(&TickRecord) -> Result<(), String>,
        progress: &mut dyn FnMut(f64),
    ) -> Result<RunSummary, RunError> {
        let mut params = self.setup.params.clone();
        params.optimal_term = optimal;
        let controller = Box::new(Controller::new(self.setup.slave.clone(), params)?);
        self.run_with(controller, camera, on_tick, progress)
    }

    /// Runs the scenario once with the controller of `method` (see [`crate::methods`]).
    pub fn run_method(
        &self,
        method: Method,
        camera: &mut dyn ObstacleCamera,
        on_tick: &mut dyn FnMut(&TickRecord) -> Result<(), String>,
        progress: &mut dyn FnMut(f64),
    ) -> Result<RunSummary, RunError> {
        let controller = methods::build(method, self.setup.slave.clone(), &self.setup.params)?;
        self.run_with(controller, camera, on_tick, progress)
    }

    /// Runs the scenario once with `controller` in the loop.
    pub fn run_with(
        &self,
        mut controller: Box<dyn SlaveController>,
        camera: &mut dyn ObstacleCamera,
        on_tick: &mut dyn FnMut(&TickRecord) -> Result<(), String>,
        progress: &mut dyn FnMut(f64),
    ) -> Result<RunSummary, RunError> {
        let wall = Instant::now();
        let s = &self.setup;
        let n = s.slave.dof();
        let m = s.params.task_dim();
        let optimal = matches!(controller.name(), "paper" | "closest_point");
        let params = controller.params().clone();
        let h = params.period;
        let ticks = (s.duration / h).round() as usize;
        let mut master = MasterTarget::new(Box::new(s.master), &params);
        let mut plant = Plant::new(s.plant_model.clone(), &s.slave_q0);
        let mut encoders = Encoders::new(
            n,
            s.encoders.counts_per_rev,
            s.encoders.noise_rad,
            s.encoders.seed,
        );
        let mut schedule = FrameSchedule::new(s.camera.rate_hz, s.camera.latency_s);
        let mut summary = SummaryAccumulator::new(n, ticks, s.transient, &s.params.joint_center);
        let mut truth: Vec<(Vector3<f64>, f64)> = s
            .obstacles
            .iter()
            .map(|o| (o.position(0.0), o.radius))
            .collect();
        let mut links = vec![(Vector3::zeros(), Vector3::zeros()); n];
        let mut clearance = vec![f64::INFINITY; n];
        let mut tau = vec![0.0; n];
        let mut tau_o = vec![0.0; n];
        let (mut target, mut tool, mut error) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        let mut objective = 0.0;
        let mut master_q = s.master_start();
        let link_radius = s.params.link_radius;
        let mut next_progress = 0;
        for k in 0..ticks {
            let t = k as f64 * h;
            // The true scene.
            plant.kinematics();
            let data = plant.data();
            for i in 0..n {
                links[i] = (data.link_start[i], data.link_end[i]);
            }
            for (slot, obstacle) in truth.iter_mut().zip(&s.obstacles) {
                slot.0 = obstacle.position(t);
            }
            for i in 0..n {
                clearance[i] = truth
                    .iter()
                    .map(|(p, r)| segment_distance(p, &links[i].0, &links[i].1) - r - link_radius)
                    .fold(f64::INFINITY, f64::min);
            }
            // Sensors.
            if schedule.frame_due(t) {
                let scene = SceneView {
                    time: t,
                    obstacles: &truth,
                    links: &links,
                    link_radius,
                };
                schedule
                    .capture(camera, &scene)
                    .map_err(|message| RunError::Camera { t, message })?;
            }
            schedule.deliver(t);
            if let Some(q) = s.operator.joints(t) {
                master_q = q;
            }
            let q_read = encoders.read(&plant.q);
            let started = Instant::now();
            let result = master.target(t, &master_q).and_then(|target| {
                controller.step(&ControlInput {
                    time: t,
                    q: q_read,
                    v: plant.v.as_slice(),
                    target,
                    obstacles: &schedule.held,
                })
            });
            let step_ns = started.elapsed().as_nanos() as f64;
            let (rejected, saturated, clamped, sensitivity, relaxed) = match result {
                Ok(report) => {
                    tau.copy_from_slice(report.tau.as_slice());
                    tau_o.copy_from_slice(report.tau_o.as_slice());
                    target = report.target;
                    tool = report.tool;
                    error = report.error;
                    objective = report.objective;
                    (
                        false,
                        report.saturated_joints > 0,
                        report.sensitivity_clamped,
                        report.max_abs_sensitivity,
                        report.constraints_relaxed,
                    )
                }
                Err(_) => (true, false, false, 0.0, false),
            };
            let error_norm = error[..m].iter().map(|e| e * e).sum::<f64>().sqrt();
            summary.tick(
                t,
                error_norm,
                &clearance,
                plant.q.as_slice(),
                &tau,
                &tau_o,
                sensitivity,
                saturated,
                clamped,
                rejected,
                relaxed,
                step_ns,
            );
            let record = TickRecord {
                t,
                q: plant.q.as_slice(),
                v: plant.v.as_slice(),
                target: &target[..m],
                tool: &tool[..m],
                error: &error[..m],
                tau: &tau,
                tau_o: &tau_o,
                measured: &schedule.held,
                truth: &truth,
                clearance: &clearance,
                objective,
            };
            on_tick(&record).map_err(|message| RunError::Log { t, message })?;
            plant
                .advance(&tau, h, s.substeps)
                .map_err(|source| RunError::Plant { t, source })?;
            if k * 100 >= next_progress * ticks {
                progress(k as f64 / ticks as f64);
                next_progress += 1;
            }
        }
        progress(1.0);
        let camera_name = camera.name().to_string();
        Ok(summary.finish(
            optimal,
            &camera_name,
            s.duration,
            &s.params.joint_limit,
            wall.elapsed().as_secs_f64(),
        ))
    }
}

impl ExperimentSetup {
    /// The master's joints at t = 0.
    pub fn master_start(&self) -> [f64; 3] {
        self.operator
            .joints(0.0)
            .unwrap_or([0.0, std::f64::consts::FRAC_PI_2, 0.0])
    }
}
