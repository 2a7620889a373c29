//! Runs a scenario: plant, sensors, operator and obstacles around the controller, tick by tick.
//!
//! Each tick: the true scene (link segments, obstacle centres, clearances) from the plant's
//! state; a camera frame when one is due and the frames whose latency has passed; the encoders'
//! reading and the master's target; one controller step (a rejected step holds the previous
//! torque and is counted, with the first time and reason); the tick's record to the caller; the
//! plant advanced to the next tick with the torque held. Tick k runs at k·T + U(0, jitter)
//! (the scenario's control-period jitter, seeded by the encoders' seed; on time without it).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use nalgebra::Vector3;
use telesync_core::control::{
    segment_distance, ControlInput, Controller, MasterTarget, ObstacleObservation, SlaveController,
};
use telesync_core::rng::SplitMix64;
use thiserror::Error;

use crate::methods::{self, Method};
use crate::plant::Plant;
use crate::scenario::ExperimentSetup;
use crate::sensors::{Encoders, FrameSchedule, ObstacleCamera, SceneView};
use crate::summary::{RunSummary, SummaryAccumulator, TickSample};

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

/// Receives each tick's record; an error stops the run ([`RunError::Log`]).
pub type TickSink<'a> = dyn FnMut(&TickRecord) -> Result<(), String> + 'a;

impl Experiment {
    pub fn new(setup: ExperimentSetup) -> Self {
        Self { setup }
    }

    /// Runs the scenario once, with the optimal term on or off, seeing obstacles through
    /// `camera`. `on_tick` receives every tick's record; `progress` the fraction done (every 1 %).
    pub fn run(
        &self,
        optimal: bool,
        camera: &mut dyn ObstacleCamera,
        on_tick: &mut TickSink,
        progress: &mut dyn FnMut(f64),
    ) -> Result<RunSummary, RunError> {
        self.run_until(optimal, camera, on_tick, progress, &AtomicBool::new(false))
    }

    /// [`Experiment::run`], stopping before the next tick once `stop` is set: the summary then
    /// says the run was interrupted, with the ticks done.
    pub fn run_until(
        &self,
        optimal: bool,
        camera: &mut dyn ObstacleCamera,
        on_tick: &mut TickSink,
        progress: &mut dyn FnMut(f64),
        stop: &AtomicBool,
    ) -> Result<RunSummary, RunError> {
        let mut params = self.setup.params.clone();
        params.optimal_term = optimal;
        let controller = Box::new(Controller::with_safety(
            self.setup.slave.clone(),
            params,
            self.setup.safety_params(),
        )?);
        self.run_with(controller, camera, on_tick, progress, stop)
    }

    /// Runs the scenario once with the controller of `method` (see [`crate::methods`]).
    pub fn run_method(
        &self,
        method: Method,
        camera: &mut dyn ObstacleCamera,
        on_tick: &mut TickSink,
        progress: &mut dyn FnMut(f64),
    ) -> Result<RunSummary, RunError> {
        self.run_method_until(method, camera, on_tick, progress, &AtomicBool::new(false))
    }

    /// [`Experiment::run_method`], stopping before the next tick once `stop` is set.
    pub fn run_method_until(
        &self,
        method: Method,
        camera: &mut dyn ObstacleCamera,
        on_tick: &mut TickSink,
        progress: &mut dyn FnMut(f64),
        stop: &AtomicBool,
    ) -> Result<RunSummary, RunError> {
        let s = &self.setup;
        let controller = methods::build(method, s.slave.clone(), &s.params, &s.safety_params())?;
        self.run_with(controller, camera, on_tick, progress, stop)
    }

    /// Runs the scenario once with `controller` in the loop, stopping before the next tick once
    /// `stop` is set.
    pub fn run_with(
        &self,
        controller: Box<dyn SlaveController>,
        camera: &mut dyn ObstacleCamera,
        on_tick: &mut TickSink,
        progress: &mut dyn FnMut(f64),
        stop: &AtomicBool,
    ) -> Result<RunSummary, RunError> {
        let wall = Instant::now();
        let s = &self.setup;
        let ticks = s.ticks();
        let optimal = controller.params().optimal_term
            && matches!(controller.name(), "paper" | "closest_point");
        let name = controller.name();
        let mut loop_ = Loop::new(s, controller);
        let mut next_progress = 0;
        let mut t = loop_.tick_time(0);
        for k in 0..ticks {
            if stop.load(Ordering::Relaxed) {
                loop_.summary.interrupt();
                break;
            }
            let next = loop_.tick_time(k + 1);
            // On time, the plant advances by the period itself: (k+1)·T − k·T differs from T in
            // its last bits, and a loop that steps by T (an embedder's, the Python package's)
            // must see the same plant.
            let interval = if s.period_jitter > 0.0 {
                next - t
            } else {
                loop_.period
            };
            loop_.tick(t, interval, camera, on_tick)?;
            t = next;
            if k * 100 >= next_progress * ticks {
                progress(k as f64 / ticks as f64);
                next_progress += 1;
            }
        }
        progress(1.0);
        Ok(loop_
            .summary
            .finish(
                optimal,
                camera.name(),
                s.duration,
                &s.params.joint_limit,
                wall.elapsed().as_secs_f64(),
            )
            .of_controller(name))
    }
}

/// The state of one run between ticks (preallocated: nothing is allocated per tick).
struct Loop<'s> {
    setup: &'s ExperimentSetup,
    period: f64,
    /// Draws each tick's lateness U(0, jitter).
    jitter: SplitMix64,
    master: MasterTarget,
    controller: Box<dyn SlaveController>,
    plant: Plant,
    encoders: Encoders,
    schedule: FrameSchedule,
    summary: SummaryAccumulator,
    truth: Vec<(Vector3<f64>, f64)>,
    links: Vec<(Vector3<f64>, Vector3<f64>)>,
    clearance: Vec<f64>,
    tau: Vec<f64>,
    tau_o: Vec<f64>,
    target: [f64; 3],
    tool: [f64; 3],
    error: [f64; 3],
    objective: f64,
    master_q: [f64; 3],
}

impl<'s> Loop<'s> {
    fn new(s: &'s ExperimentSetup, controller: Box<dyn SlaveController>) -> Self {
        let n = s.slave.dof();
        let params = controller.params();
        let e = &s.encoders;
        Self {
            setup: s,
            period: params.period,
            jitter: SplitMix64::new(e.seed ^ 0x6a17_7e12),
            master: MasterTarget::new(Box::new(s.master), params),
            controller,
            plant: Plant::new(s.simulated_slave().clone(), &s.slave_q0),
            encoders: Encoders::new(n, e.counts_per_rev, e.noise_rad, e.seed),
            schedule: FrameSchedule::new(s.camera.rate_hz, s.camera.latency_s).with_drops(
                s.camera.drop_probability.unwrap_or(0.0),
                s.camera.seed ^ 0xd209_f4a3,
            ),
            summary: SummaryAccumulator::new(n, s.ticks(), s.transient, &s.params.joint_center),
            truth: s
                .obstacles
                .iter()
                .map(|o| (o.position(0.0), o.radius))
                .collect(),
            links: vec![(Vector3::zeros(), Vector3::zeros()); n],
            clearance: vec![f64::INFINITY; n],
            tau: vec![0.0; n],
            tau_o: vec![0.0; n],
            target: [0.0; 3],
            tool: [0.0; 3],
            error: [0.0; 3],
            objective: 0.0,
            master_q: s.master_start(),
        }
    }

    /// Time of tick k (s): k·T, late by U(0, jitter) with a jitter.
    fn tick_time(&mut self, k: usize) -> f64 {
        let on_time = k as f64 * self.period;
        if self.setup.period_jitter > 0.0 {
            on_time + self.jitter.uniform(0.0, self.setup.period_jitter)
        } else {
            on_time
        }
    }

    /// One control tick at time t, the plant then advanced over `interval` (s).
    fn tick(
        &mut self,
        t: f64,
        interval: f64,
        camera: &mut dyn ObstacleCamera,
        on_tick: &mut TickSink,
    ) -> Result<(), RunError> {
        self.observe_scene(t);
        self.sense(t, camera)?;
        self.control(t);
        let m = self.setup.params.task_dim();
        let record = TickRecord {
            t,
            q: self.plant.q.as_slice(),
            v: self.plant.v.as_slice(),
            target: &self.target[..m],
            tool: &self.tool[..m],
            error: &self.error[..m],
            tau: &self.tau,
            tau_o: &self.tau_o,
            measured: &self.schedule.held,
            truth: &self.truth,
            clearance: &self.clearance,
            objective: self.objective,
        };
        on_tick(&record).map_err(|message| RunError::Log { t, message })?;
        self.plant
            .advance(&self.tau, interval, self.setup.substeps)
            .map_err(|source| RunError::Plant { t, source })
    }

    /// The true link segments, obstacle centres and clearances at time t.
    fn observe_scene(&mut self, t: f64) {
        self.plant.kinematics();
        let data = self.plant.data();
        for (link, (start, end)) in self
            .links
            .iter_mut()
            .zip(data.link_start.iter().zip(&data.link_end))
        {
            *link = (*start, *end);
        }
        for (slot, obstacle) in self.truth.iter_mut().zip(&self.setup.obstacles) {
            slot.0 = obstacle.position(t);
        }
        let link_radius = self.setup.params.link_radius;
        for (c, (a, b)) in self.clearance.iter_mut().zip(&self.links) {
            *c = self
                .truth
                .iter()
                .map(|(p, r)| segment_distance(p, a, b) - r - link_radius)
                .fold(f64::INFINITY, f64::min);
        }
    }

    /// A camera frame when one is due, the frames whose latency has passed, the master's joints.
    fn sense(&mut self, t: f64, camera: &mut dyn ObstacleCamera) -> Result<(), RunError> {
        if self.schedule.frame_due(t) {
            let scene = SceneView {
                time: t,
                obstacles: &self.truth,
                links: &self.links,
                link_radius: self.setup.params.link_radius,
            };
            self.schedule
                .capture(camera, &scene)
                .map_err(|message| RunError::Camera { t, message })?;
        }
        self.schedule.deliver(t);
        if let Some(q) = self.setup.operator.joints(t) {
            self.master_q = q;
        }
        Ok(())
    }

    /// One controller step on the encoders' reading; a rejected step holds the previous torque.
    fn control(&mut self, t: f64) {
        let q_read = self.encoders.read(&self.plant.q);
        let started = Instant::now();
        let controller = &mut self.controller;
        // The master's reading counts in its velocity estimate only if the step is accepted.
        let master = &mut self.master;
        let result = master.propose(t, &self.master_q).and_then(|reading| {
            let report = controller.step(&ControlInput {
                time: t,
                q: q_read,
                v: self.plant.v.as_slice(),
                target: reading.target,
                obstacles: &self.schedule.held,
            })?;
            master.commit(&reading);
            Ok(report)
        });
        let step_ns = started.elapsed().as_nanos() as f64;
        if let Ok(report) = &result {
            self.tau.copy_from_slice(report.tau.as_slice());
            self.tau_o.copy_from_slice(report.tau_o.as_slice());
            self.target = report.target;
            self.tool = report.tool;
            self.error = report.error;
            self.objective = report.objective;
        }
        let m = self.setup.params.task_dim();
        let error_norm = self.error[..m].iter().map(|e| e * e).sum::<f64>().sqrt();
        self.summary.tick(&TickSample {
            t,
            error_norm,
            clearance: &self.clearance,
            q: self.plant.q.as_slice(),
            tau: &self.tau,
            tau_o: &self.tau_o,
            step: result.as_ref().copied(),
            step_ns,
        });
    }
}
