//! The camera node: obstacle observations at the camera rate, each stamped with its capture
//! time and published after the scenario's latency. The simulated camera (rendered frames
//! through the detection pipeline, or the true positions with noise, as the scenario says) sees
//! the scenario's scripted obstacles and the slave's links at their last published joint state.

use std::path::PathBuf;

use anyhow::{anyhow, Result};
use clap::Args;
use nalgebra::Vector3;
use telesync_core::control::ObstacleObservation;
use telesync_core::kinematics::forward_kinematics;
use telesync_core::RobotData;
use telesync_sim::scenario::ExperimentSetup;
use telesync_sim::sensors::SceneView;

use super::{frames, NodeArgs, NodeContext};
use crate::protocol::{Body, Obstacle, Topic};
use crate::transport::{Outbox, Receiver};

/// The camera node: the simulated camera, or recorded frames with `--frames`.
#[derive(Debug, Clone, Args)]
pub struct CameraArgs {
    #[command(flatten)]
    pub node: NodeArgs,
    /// A folder of PNG/JPEG frames, published in name order instead of the simulated camera.
    #[arg(long, value_name = "DIR", requires_all = ["calibration", "rate"])]
    pub frames: Option<PathBuf>,
    /// Calibration TOML of the frames (see `telesync calibrate`).
    #[arg(long, value_name = "FILE", requires = "frames")]
    pub calibration: Option<PathBuf>,
    /// Frames per second, 0 < HZ ≤ 1000.
    #[arg(long, value_name = "HZ", requires = "frames", value_parser = frames::parse_rate)]
    pub rate: Option<f64>,
    /// Fixed threshold 0-255 of the frames; Otsu's if omitted (as `telesync detect`).
    #[arg(long, requires = "frames")]
    pub threshold: Option<u8>,
    /// Smallest blob kept (pixels), as `telesync detect`.
    #[arg(long, default_value_t = 20)]
    pub min_area: u32,
}

pub fn run(a: &CameraArgs) -> Result<()> {
    let args = &a.node;
    let mut ctx = NodeContext::start("camera", args)?;
    if let (Some(dir), Some(calibration), Some(rate)) = (&a.frames, &a.calibration, a.rate) {
        let detector = telesync_vision::DetectorConfig {
            threshold: a.threshold.map_or(
                telesync_vision::Threshold::Otsu,
                telesync_vision::Threshold::Fixed,
            ),
            min_area: a.min_area,
        };
        frames::publish(
            &mut ctx,
            &args.net,
            &args.mute,
            dir,
            calibration,
            rate,
            &detector,
        )?;
    } else {
        simulate(&mut ctx, args)?;
    }
    ctx.events.event(ctx.clock.time(), "end", "");
    Ok(())
}

/// The simulated camera: frame j captured at j / rate, published after the latency.
fn simulate(ctx: &mut NodeContext, args: &NodeArgs) -> Result<()> {
    let setup = ctx.scenario.setup.clone();
    let rate = setup.camera.rate_hz;
    if !(rate > 0.0 && rate <= 1000.0) {
        return Err(anyhow!("camera rate_hz {rate}: expected 0 < rate ≤ 1000"));
    }
    let mut camera = setup
        .obstacle_camera()
        .map_err(|e| anyhow!("the scenario's [camera] section: {e}"))?;
    let net = &args.net;
    let session = net.open()?;
    let mut out = Outbox::new(&session, &net.prefix, Topic::Obstacles, net.token)?;
    out.mute = args.mute.clone();
    let mut state_in = Receiver::new(&session, &net.prefix, Topic::JointState, net.token)?;
    let mut scene = Scene::new(&setup);
    let mut seen: Vec<ObstacleObservation> = Vec::with_capacity(8);
    let mut frame: Vec<Obstacle> = Vec::with_capacity(8);
    let duration = ctx.ticks as f64 * setup.params.period;
    let mut j = 0u64;
    loop {
        let t = j as f64 / rate;
        if t >= duration {
            break;
        }
        j += 1;
        ctx.clock.sleep_until(t);
        scene.update(t, &mut state_in);
        if let Err(e) = camera.capture(&scene.view(t), &mut seen) {
            ctx.events.event(t, "capture_failed", &e);
            continue;
        }
        frame.clear();
        frame.extend(seen.iter().map(|o| Obstacle {
            position: [o.position.x, o.position.y, o.position.z],
            radius: o.radius,
        }));
        ctx.clock.sleep_until(t + setup.camera.latency_s);
        if let Err(e) = out.send(t, Body::obstacles(&frame)) {
            ctx.events.event(t, "send_failed", &format!("{e:#}"));
        }
    }
    Ok(())
}

/// What the camera sees: the true obstacles and the slave's links at its last joint state.
struct Scene<'s> {
    setup: &'s ExperimentSetup,
    data: RobotData<f64>,
    q: Vec<f64>,
    truth: Vec<(Vector3<f64>, f64)>,
    links: Vec<(Vector3<f64>, Vector3<f64>)>,
}

impl<'s> Scene<'s> {
    fn new(setup: &'s ExperimentSetup) -> Self {
        Self {
            setup,
            data: RobotData::<f64>::new(&setup.slave),
            q: setup.slave_q0.clone(),
            truth: setup
                .obstacles
                .iter()
                .map(|o| (o.position(0.0), o.radius))
                .collect(),
            links: vec![(Vector3::zeros(), Vector3::zeros()); setup.slave.dof()],
        }
    }

    /// The links at the newest joint state received, the obstacles at time `t`.
    fn update(&mut self, t: f64, state_in: &mut Receiver) {
        let n = self.links.len();
        if let Some(m) = state_in.latest() {
            if let Body::JointState { q: sq, .. } = m.body {
                if sq.len() == n {
                    self.q.copy_from_slice(sq.as_slice());
                }
            }
        }
        forward_kinematics(&self.setup.slave, &mut self.data, &self.q);
        for i in 0..n {
            self.links[i] = (self.data.link_start[i], self.data.link_end[i]);
        }
        for (slot, o) in self.truth.iter_mut().zip(&self.setup.obstacles) {
            slot.0 = o.position(t);
        }
    }

    fn view(&self, t: f64) -> SceneView<'_> {
        SceneView {
            time: t,
            obstacles: &self.truth,
            links: &self.links,
            link_radius: self.setup.params.link_radius,
        }
    }
}
