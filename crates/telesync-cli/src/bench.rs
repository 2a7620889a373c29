//! `telesync bench`: the speed goals, measured on this machine.

use std::hint::black_box;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use nalgebra::Vector3;
use serde_json::json;
use telesync_core::control::{
    ControlInput, Controller, ControllerParams, ObstacleObservation, SafetyParams, StepStatus,
    TaskTarget,
};
use telesync_core::dynamics::{articulated_body_forward_dynamics, forward_dynamics};
use telesync_core::robots::{paper_slave, uniform_chain};
use telesync_core::scalar::{seeded, Dual};
use telesync_core::{RobotData, RobotModel};
use telesync_sim::sensors::{ObstacleCamera, SceneView, TruePositionCamera};
use telesync_sim::stats::percentile;
use telesync_sim::{Experiment, Scenario};
use telesync_vision::VisionCamera;

#[derive(Args)]
pub struct BenchArgs {
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Fewer iterations (a quick check, less stable numbers).
    #[arg(long)]
    quick: bool,
}

/// The 7-DOF arm with a 3-D task in the Panda's ready pose.
pub fn arm7() -> (RobotModel, ControllerParams, Vec<f64>) {
    let model = telesync_sim::robots::arm7();
    let params = telesync_sim::robots::spatial_params(&model, [0.1, 0.2, 0.59]);
    (model, params, telesync_sim::robots::ARM7_READY.to_vec())
}

/// (p50, p99) of `samples`, by the same nearest-rank rule as the run summaries.
fn percentiles(mut samples: Vec<f64>) -> (f64, f64) {
    (
        percentile(&mut samples, 50.0),
        percentile(&mut samples, 99.0),
    )
}

/// Step times (ns): p50, p99, and how many of the timed steps the joint-limit guard acted on.
struct StepTimes {
    p50: f64,
    p99: f64,
    guarded: usize,
    timed: usize,
}

/// The state a step is timed at, held still: joint positions (rad) and velocities (rad/s), and
/// the centre of one 20 mm obstacle (m).
struct StepState {
    q: Vec<f64>,
    v: Vec<f64>,
    obstacle: Vector3<f64>,
}

impl StepState {
    /// Joints at `q`, each moving at 0.05 rad/s, the obstacle at (0.05, −0.28) m.
    fn slow(q: Vec<f64>) -> Self {
        let v = vec![0.05; q.len()];
        Self {
            q,
            v,
            obstacle: Vector3::new(0.05, -0.28, 0.0),
        }
    }
}

/// Controller step times over `iterations` steps after a warm-up, at `state`.
///
/// The divergence monitor is off: it would read the still state as a runaway and hold the
/// optimal term off, and a held step (no sensitivities) is not the step to time. Every timed
/// step is checked to have run the optimal term.
fn step_times(
    model: RobotModel,
    params: ControllerParams,
    state: StepState,
    iterations: usize,
) -> StepTimes {
    let mut safety = SafetyParams::for_model(&model, &params);
    safety.monitor.enabled = false;
    let mut ctrl = Controller::with_safety(model, params, safety).expect("valid parameters");
    let obstacles = [ObstacleObservation {
        position: state.obstacle,
        radius: 0.02,
        stamp: 0.0,
    }];
    // (time in ns, whether the guard acted) of one step.
    let mut step = |k: usize| {
        let input = ControlInput {
            time: k as f64 * 0.002,
            q: &state.q,
            v: &state.v,
            target: TaskTarget::still([0.2, -0.3, 0.0]),
            obstacles: &obstacles,
        };
        let start = Instant::now();
        let report = black_box(ctrl.step(black_box(&input)).expect("a finite step"));
        let elapsed = start.elapsed().as_nanos() as f64;
        assert_ne!(report.status, StepStatus::OptimalTermHeld);
        (elapsed, report.guarded_joints > 0)
    };
    // Warm-up: at least 0.3 s of steps, so that the processor's clock has settled.
    let warm = Instant::now();
    let mut k = 0usize;
    while warm.elapsed().as_secs_f64() < 0.3 {
        step(k);
        k += 1;
    }
    let (samples, guards): (Vec<f64>, Vec<bool>) = (k..k + iterations).map(&mut step).unzip();
    let guarded = guards.iter().filter(|&&g| g).count();
    let (p50, p99) = percentiles(samples);
    StepTimes {
        p50,
        p99,
        guarded,
        timed: iterations,
    }
}

/// The clock's own cost (ns) in a timed interval: the p50 of `samples` intervals with nothing
/// between the two readings, as [`step_times`] reads the clock around each step. The step times
/// include it; the bench reports it beside them rather than subtract it.
fn clock_ns_p50(samples: usize) -> f64 {
    let times = (0..samples)
        .map(|_| {
            let start = Instant::now();
            black_box(());
            start.elapsed().as_nanos() as f64
        })
        .collect();
    percentiles(times).0
}

/// Median time (ns) of `f`, timed in batches of `batch` calls.
fn median_ns(batches: usize, batch: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..batch {
        f();
    }
    let mut samples = Vec::with_capacity(batches);
    for _ in 0..batches {
        let start = Instant::now();
        for _ in 0..batch {
            f();
        }
        samples.push(start.elapsed().as_nanos() as f64 / batch as f64);
    }
    percentiles(samples).0
}

/// Forward-dynamics times (ns): (mass matrix + Cholesky, articulated-body algorithm), each in
/// f64 and with N dual directions (q, v and τ seeded along rotating unit directions).
struct DynamicsTimes {
    crba_f64: f64,
    crba_dual: f64,
    aba_f64: f64,
    aba_dual: f64,
}

fn forward_dynamics_ns<const N: usize>(model: &RobotModel, batches: usize) -> DynamicsTimes {
    let n = model.dof();
    let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
    let v: Vec<f64> = (0..n).map(|i| 0.2 - 0.05 * i as f64).collect();
    let tau: Vec<f64> = (0..n).map(|i| 0.5 - 0.1 * i as f64).collect();
    let mut data = RobotData::<f64>::new(model);
    let crba_f64 = median_ns(batches, 1000, || {
        forward_dynamics(model, &mut data, black_box(&q), &v, &tau).unwrap()
    });
    let aba_f64 = median_ns(batches, 1000, || {
        articulated_body_forward_dynamics(model, &mut data, black_box(&q), &v, &tau).unwrap()
    });
    let dual = |x: &[f64], offset: usize| -> Vec<Dual<N>> {
        x.iter()
            .enumerate()
            .map(|(i, &xi)| {
                let mut e = [0.0; N];
                e[(i + offset) % N] = 1.0;
                seeded(xi, e)
            })
            .collect()
    };
    let (qd, vd, td) = (dual(&q, 0), dual(&v, 1), dual(&tau, 2));
    let mut dual_data = RobotData::<Dual<N>>::new(model);
    let crba_dual = median_ns(batches, 200, || {
        forward_dynamics(model, &mut dual_data, black_box(&qd), &vd, &td).unwrap()
    });
    let aba_dual = median_ns(batches, 200, || {
        articulated_body_forward_dynamics(model, &mut dual_data, black_box(&qd), &vd, &td).unwrap()
    });
    DynamicsTimes {
        crba_f64,
        crba_dual,
        aba_f64,
        aba_dual,
    }
}

/// CPU time this thread has run (s), from Linux's /proc/thread-self/schedstat (nanoseconds);
/// `None` elsewhere. On a shared machine it counts what the run costs, not the waits.
fn thread_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// What [`paper_runs`] measured.
struct PaperRuns {
    /// Wall seconds of both runs at once.
    wall: f64,
    /// Simulated seconds, both runs'.
    simulated: f64,
    /// CPU seconds of both threads together, where the system says.
    cpu: Option<f64>,
    /// The optimal-term run's own controller steps: the p50 and p99 (ns) over its ticks as it
    /// times them (the master's reading and the step), and on how many the guard acted.
    steps: StepTimes,
}

/// Both runs of the paper's experiment (no logs, no figures), at once on two threads as `telesync
/// run` runs them.
fn paper_runs(vision: bool) -> Result<PaperRuns> {
    let experiment = Experiment::new(Scenario::paper().build()?);
    // One run on this thread: its CPU seconds.
    let run = |optimal: bool| -> Result<(Option<f64>, StepTimes)> {
        let cpu_start = thread_cpu_s();
        let mut camera: Box<dyn ObstacleCamera> = if vision {
            experiment.setup.obstacle_camera()?
        } else {
            Box::new(TruePositionCamera::new(0.0, 1))
        };
        let summary = experiment.run(optimal, camera.as_mut(), &mut |_| Ok(()), &mut |_| {})?;
        if !summary.completed {
            anyhow::bail!(
                "the paper's experiment did not complete: its timings would not be the run's"
            );
        }
        let steps = StepTimes {
            p50: summary.controller_step_ns.p50,
            p99: summary.controller_step_ns.p99,
            guarded: summary.limit_guard_ticks as usize,
            timed: summary.ticks as usize,
        };
        Ok((cpu_start.zip(thread_cpu_s()).map(|(a, b)| b - a), steps))
    };
    let start = Instant::now();
    let (main, pid) = std::thread::scope(|scope| {
        let pid = scope.spawn(|| run(false));
        let main = run(true);
        (
            main,
            pid.join().unwrap_or_else(|p| std::panic::resume_unwind(p)),
        )
    });
    let wall = start.elapsed().as_secs_f64();
    let ((main_cpu, steps), (pid_cpu, _)) = (main?, pid?);
    Ok(PaperRuns {
        wall,
        simulated: 2.0 * experiment.setup.duration,
        cpu: main_cpu.zip(pid_cpu).map(|(a, b)| a + b),
        steps,
    })
}

fn vision_frame_ms(frames: usize) -> f64 {
    let experiment = Experiment::new(
        Scenario::paper()
            .build()
            .expect("the paper scenario builds"),
    );
    let mut camera = VisionCamera::from_config(&experiment.setup.camera_config())
        .expect("the paper's camera is valid");
    let obstacles = [(Vector3::new(-0.05, -0.28, 0.0), 0.02)];
    let links = [
        (Vector3::zeros(), Vector3::new(0.1, -0.17, 0.0)),
        (Vector3::new(0.1, -0.17, 0.0), Vector3::new(0.2, -0.28, 0.0)),
        (Vector3::new(0.2, -0.28, 0.0), Vector3::new(0.24, -0.3, 0.0)),
    ];
    let scene = SceneView {
        time: 0.0,
        obstacles: &obstacles,
        links: &links,
        link_radius: 0.01,
    };
    let mut out = Vec::new();
    median_ns(frames, 1, || camera.capture(&scene, &mut out).unwrap()) / 1e6
}

pub fn bench(args: &BenchArgs) -> Result<()> {
    let (steps, batches, frames) = if args.quick {
        (2_000, 20, 20)
    } else {
        (50_000, 200, 300)
    };
    let say = |text: String| {
        if !args.json {
            eprintln!("{text}");
        }
    };
    say("measuring controller steps…".into());
    let slave = paper_slave();
    // Far from its target the arm is commanded an acceleration that would carry joint 3 past its
    // speed limit within a period: the guard's speed envelope acts on every step.
    let planar3 = step_times(
        slave.clone(),
        ControllerParams::paper(3),
        StepState::slow(vec![0.3, 0.9, 1.1]),
        steps,
    );
    // Closer to it and moving, the obstacle nearer the links: the guard is silent, as on nearly
    // every tick of the paper's experiment (the divan bench's state).
    let planar3_silent = step_times(
        slave.clone(),
        ControllerParams::paper(3),
        StepState {
            q: vec![0.3, 0.4, 0.5],
            v: vec![0.2, 0.15, 0.1],
            obstacle: Vector3::new(0.05, -0.2, 0.0),
        },
        steps,
    );
    let (arm, arm_params, ready) = arm7();
    let arm7_step = step_times(arm.clone(), arm_params, StepState::slow(ready), steps / 5);
    let clock = clock_ns_p50(steps);
    say("measuring forward dynamics…".into());
    let p3 = forward_dynamics_ns::<3>(&slave, batches);
    let a7 = forward_dynamics_ns::<7>(&arm, batches);
    say("running the paper's experiment (both runs at once) with each camera…".into());
    let PaperRuns {
        wall,
        simulated,
        cpu,
        steps: paper_steps,
    } = paper_runs(false)?;
    let PaperRuns {
        wall: wall_camera,
        cpu: cpu_camera,
        ..
    } = paper_runs(true)?;
    say("measuring the vision pipeline and the scaling with joints…".into());
    let frame_ms = vision_frame_ms(frames);
    let mut scaling = Vec::new();
    for n in [3usize, 7, 14, 28] {
        let q: Vec<f64> = (0..n).map(|i| 0.9 / n as f64 + 0.01 * i as f64).collect();
        let times = step_times(
            uniform_chain(n),
            ControllerParams::paper(n),
            StepState::slow(q),
            (steps / n).max(200),
        );
        scaling.push((n, times.p50));
    }
    let exponent = {
        let (a, b) = (scaling[1], scaling[3]);
        (b.1 / a.1).ln() / (b.0 as f64 / a.0 as f64).ln()
    };
    let realtime = simulated / wall;
    let realtime_camera = simulated / wall_camera;
    let out = json!({
        "controller_step_ns": {
            "planar3": { "p50": planar3.p50, "p99": planar3.p99, "guarded_steps": planar3.guarded, "timed_steps": planar3.timed },
            "planar3_guard_silent": { "p50": planar3_silent.p50, "p99": planar3_silent.p99, "guarded_steps": planar3_silent.guarded, "timed_steps": planar3_silent.timed },
            "planar3_paper_run": { "p50": paper_steps.p50, "p99": paper_steps.p99, "guarded_steps": paper_steps.guarded, "timed_steps": paper_steps.timed },
            "arm7": { "p50": arm7_step.p50, "p99": arm7_step.p99, "guarded_steps": arm7_step.guarded, "timed_steps": arm7_step.timed },
        },
        "clock_ns_p50": clock,
        "forward_dynamics_ns": {
            "planar3_f64": p3.crba_f64, "planar3_dual": p3.crba_dual,
            "arm7_f64": a7.crba_f64, "arm7_dual": a7.crba_dual,
            "planar3_aba_f64": p3.aba_f64, "planar3_aba_dual": p3.aba_dual,
            "arm7_aba_f64": a7.aba_f64, "arm7_aba_dual": a7.aba_dual,
        },
        "paper_run": {
            "wall_s": wall, "realtime_factor": realtime,
            "wall_s_with_camera": wall_camera, "realtime_factor_with_camera": realtime_camera,
            "cpu_s": cpu, "realtime_factor_cpu": cpu.map(|c| simulated / c),
            "cpu_s_with_camera": cpu_camera,
            "runs": 2, "threads": 2, "simulated_s": simulated,
        },
        "vision_frame_ms": frame_ms,
        "scaling": scaling.iter().map(|(n, p50)| json!({ "dof": n, "controller_step_ns_p50": p50 })).collect::<Vec<_>>(),
        "scaling_exponent_7_to_28": exponent,
    });
    if args.json {
        crate::outln!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    let guard = |t: &StepTimes| format!("guard acting on {} of {} steps", t.guarded, t.timed);
    crate::outln!("controller step, planar3 (3-DOF slave):  p50 {:>9.0} ns   p99 {:>9.0} ns   (goal p50 ≤ 1 µs; {})", planar3.p50, planar3.p99, guard(&planar3));
    crate::outln!(
        "  … at a state where the guard is silent: p50 {:>9.0} ns   p99 {:>9.0} ns   ({})",
        planar3_silent.p50,
        planar3_silent.p99,
        guard(&planar3_silent)
    );
    crate::outln!(
        "  … over the paper run's own ticks (optimal term on, true-position camera; the master's reading and the step): p50 {:>9.0} ns   p99 {:>9.0} ns   ({})",
        paper_steps.p50,
        paper_steps.p99,
        guard(&paper_steps)
    );
    crate::outln!(
        "  (each step time includes the clock's own cost: p50 {clock:.0} ns for an empty interval)"
    );
    crate::outln!("controller step, arm7 (7-DOF, 3-D task):  p50 {:>9.0} ns   p99 {:>9.0} ns   (goal p50 ≤ 10 µs; {})", arm7_step.p50, arm7_step.p99, guard(&arm7_step));
    crate::outln!("forward dynamics, planar3 (M + Cholesky): f64 {:.0} ns, 3 dual directions {:.0} ns   (goals 200 ns, 1 µs)", p3.crba_f64, p3.crba_dual);
    crate::outln!(
        "forward dynamics, planar3 (articulated body): f64 {:.0} ns, 3 dual directions {:.0} ns",
        p3.aba_f64,
        p3.aba_dual
    );
    crate::outln!("forward dynamics, arm7 (M + Cholesky):    f64 {:.0} ns, 7 dual directions {:.0} ns   (goals 1 µs, 5 µs)", a7.crba_f64, a7.crba_dual);
    crate::outln!(
        "forward dynamics, arm7 (articulated body):    f64 {:.0} ns, 7 dual directions {:.0} ns",
        a7.aba_f64,
        a7.aba_dual
    );
    crate::outln!("paper experiment, its two runs at once, true-position camera: {wall:.3} s wall, {realtime:.0}× real time (goal ≥ 1000×)");
    if let Some(cpu) = cpu {
        crate::outln!(
            "  … CPU of both threads: {cpu:.3} s, {:.0}× real time on one core",
            simulated / cpu
        );
    }
    crate::outln!("paper experiment, its two runs at once, camera pipeline:      {wall_camera:.3} s wall, {realtime_camera:.0}× real time (goal ≥ 60×)");
    crate::outln!(
        "one 640 × 480 vision frame (render + detect): {frame_ms:.3} ms   (goal ≤ 2 ms each)"
    );
    for (n, p50) in &scaling {
        crate::outln!("controller step, planar chain of {n:>2} joints: p50 {p50:>10.0} ns");
    }
    crate::outln!("cost growth from 7 to 28 joints: n^{exponent:.2} (goal: no worse than cubic)");
    Ok(())
}
