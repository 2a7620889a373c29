//! `telesync run`: the paper's experiment (or any scenario), its logs, summary and figures.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use telesync_core::kinematics::forward_kinematics;
use telesync_core::RobotData;
use telesync_plot::{Configuration, RunSeries};
use telesync_sim::scenario::CameraSection;
use telesync_sim::sensors::ObstacleCamera;
use telesync_sim::{Experiment, RunSummary, Scenario};
use telesync_vision::{CameraConfig, CameraMode, Threshold};

use crate::log::CsvLog;

/// Ticks between the points kept for the figures (every 10 ms at the default period).
const FIGURE_DECIMATION: usize = 5;
/// Interval of the animation's snapshots (s).
const ANIMATION_INTERVAL: f64 = 0.1;

/// The scenario's `[camera]` section as the vision crate's typed settings.
pub fn camera_config(camera: &CameraSection) -> CameraConfig {
    CameraConfig {
        mode: if camera.mode == "vision" {
            CameraMode::Vision
        } else {
            CameraMode::TruePosition
        },
        rate_hz: camera.rate_hz,
        latency_s: camera.latency_s,
        noise_m: camera.noise_m,
        width_px: camera.width_px,
        height_px: camera.height_px,
        view_center_m: camera.view_center_m,
        pixels_per_m: camera.pixels_per_m,
        pixel_noise: camera.pixel_noise,
        blur_px: camera.blur_px,
        threshold: u8::try_from(camera.threshold).map_or(Threshold::Otsu, Threshold::Fixed),
        min_area_px: camera.min_area_px,
        seed: camera.seed,
    }
}

/// The obstacle camera a scenario asks for, its settings checked.
pub fn camera_for(experiment: &Experiment) -> Result<Box<dyn ObstacleCamera>> {
    Ok(camera_config(&experiment.setup.camera)
        .build()
        .context("the scenario's [camera] section")?)
}

/// Runs one pass of the experiment into `log_path`, collecting the figures' series.
fn run_once(
    experiment: &Experiment,
    optimal: bool,
    log_path: &Path,
    label: &str,
    quiet: bool,
) -> Result<(RunSummary, RunSeries)> {
    let setup = &experiment.setup;
    let n = setup.slave.dof();
    let mut log = CsvLog::create(log_path, n, &setup.params.task_axes, setup.obstacles.len())?;
    let mut series = RunSeries {
        label: label.to_string(),
        q: vec![Vec::new(); n],
        ..Default::default()
    };
    let mut data = RobotData::<f64>::new(&setup.slave);
    let mut best = f64::INFINITY;
    let mut tick = 0usize;
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(1000)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix:>22} [{bar:40}] {percent:>3}% {elapsed_precise} {msg}",
        )
        .expect("a valid progress template")
        .progress_chars("=> "),
    );
    bar.set_prefix(format!("{} ({label})", setup.name));
    let mut camera = camera_for(experiment)?;
    let summary = experiment
        .run(
            optimal,
            camera.as_mut(),
            &mut |r| {
                log.row(r).map_err(|e| format!("{e:#}"))?;
                if tick.is_multiple_of(FIGURE_DECIMATION) {
                    series.t.push(r.t);
                    series
                        .target
                        .push([r.target[0], r.target.get(1).copied().unwrap_or(0.0)]);
                    series
                        .tool
                        .push([r.tool[0], r.tool.get(1).copied().unwrap_or(0.0)]);
                    series
                        .error
                        .push([r.error[0], r.error.get(1).copied().unwrap_or(0.0)]);
                    for (i, q) in r.q.iter().enumerate() {
                        series.q[i].push(*q);
                    }
                }
                tick += 1;
                let (link, clearance) =
                    r.clearance
                        .iter()
                        .enumerate()
                        .fold(
                            (0, f64::INFINITY),
                            |b, (i, &c)| if c < b.1 { (i, c) } else { b },
                        );
                let snapshot = r.t + 1e-9 >= series.frames.len() as f64 * ANIMATION_INTERVAL;
                if clearance < best || snapshot {
                    forward_kinematics(&setup.slave, &mut data, r.q);
                    let mut chain = vec![[data.link_start[0].x, data.link_start[0].y]];
                    chain.extend(data.link_end.iter().map(|p| [p.x, p.y]));
                    let configuration = Configuration {
                        t: r.t,
                        chain,
                        obstacles: r
                            .truth
                            .iter()
                            .map(|(p, radius)| ([p.x, p.y], *radius))
                            .collect(),
                        clearance,
                        link: link + 1,
                    };
                    if snapshot {
                        series.frames.push(configuration.clone());
                    }
                    if clearance < best {
                        best = clearance;
                        series.closest = Some(configuration);
                    }
                }
                Ok(())
            },
            &mut |fraction| bar.set_position((fraction * 1000.0) as u64),
        )
        .with_context(|| format!("the {label} run failed"))?;
    bar.finish_and_clear();
    log.finish()?;
    Ok((summary, series))
}

fn print_summary(name: &str, label: &str, s: &RunSummary) {
    let clearances: Vec<String> = s
        .min_clearance_m
        .iter()
        .map(|c| format!("{:+.1}", 1e3 * c))
        .collect();
    crate::outln!(
        "{name} [{label}, camera {}]: max error after {:.0} s {:.2} mm (rms {:.2} mm); min clearance per link (mm) [{}]; {}; max |q| {:.2} rad (limit {:.3}); max |τ_O| {:.3} N·m; max |S| {:.2}; step p50 {:.2} µs p99 {:.2} µs; {:.2} s wall",
        s.camera,
        s.transient_s,
        1e3 * s.max_error_m_after_transient,
        1e3 * s.rms_error_m_after_transient,
        clearances.join(", "),
        match s.first_collision_s {
            Some(t) => format!("COLLISION of link(s) {:?} first at {t:.2} s", s.collision_links),
            None => "no collision".to_string(),
        },
        s.max_abs_q_rad.iter().copied().fold(0.0, f64::max),
        s.joint_limit_rad.iter().copied().fold(f64::INFINITY, f64::min),
        s.max_abs_tau_o_nm,
        s.max_abs_sensitivity,
        s.controller_step_ns.p50 / 1e3,
        s.controller_step_ns.p99 / 1e3,
        s.wall_s,
    );
}

pub fn run(scenario: Option<&Path>, out: &Path, figures: bool, quiet: bool) -> Result<()> {
    let scenario = match scenario {
        Some(path) => Scenario::load(path)?,
        None => Scenario::paper(),
    };
    let experiment = Experiment::new(scenario.build()?);
    // The camera's settings are checked before anything is written.
    camera_for(&experiment)?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create the output folder {}", out.display()))?;
    let name = experiment.setup.name.clone();
    let mut written: Vec<PathBuf> = Vec::new();

    let log = out.join("log.csv");
    let (optimal, optimal_series) = run_once(&experiment, true, &log, "optimal term on", quiet)?;
    written.push(log);
    print_summary(&name, "optimal term on", &optimal);
    let mut runs = serde_json::Map::new();
    runs.insert("optimal".into(), serde_json::to_value(&optimal)?);
    let mut pid = None;
    if experiment.setup.compare_pid_only {
        let log = out.join("log_pid_only.csv");
        let (summary, series) = run_once(&experiment, false, &log, "τ_O = 0", quiet)?;
        written.push(log);
        print_summary(&name, "τ_O = 0", &summary);
        runs.insert("pid_only".into(), serde_json::to_value(&summary)?);
        pid = Some((summary, series));
    }
    // The paper's claims, as this run measured them.
    let mut outcomes = serde_json::Map::new();
    let error_ok = |s: &RunSummary| s.max_error_m_after_transient < 0.01;
    outcomes.insert("optimal_error_below_10mm".into(), json!(error_ok(&optimal)));
    outcomes.insert("optimal_no_collision".into(), json!(!optimal.collided));
    outcomes.insert(
        "optimal_joint_limits_respected".into(),
        json!(optimal.joint_limits_respected),
    );
    if let Some((p, _)) = &pid {
        outcomes.insert("pid_only_error_below_10mm".into(), json!(error_ok(p)));
        outcomes.insert(
            "pid_only_link2_collides".into(),
            json!(p.collision_links.contains(&2)),
        );
        outcomes.insert(
            "pid_only_joint_limits_respected".into(),
            json!(p.joint_limits_respected),
        );
    }
    let summary = json!({ "scenario": name, "runs": runs, "paper_outcomes": outcomes });
    let summary_path = out.join("summary.json");
    std::fs::write(
        &summary_path,
        serde_json::to_string_pretty(&summary)? + "\n",
    )
    .with_context(|| format!("cannot write {}", summary_path.display()))?;
    written.push(summary_path);
    crate::outln!("paper outcomes: {}", serde_json::to_string(&outcomes)?);

    if figures {
        let pid_series = pid.as_ref().map(|(_, s)| s);
        let transient = experiment.setup.transient;
        let limit = experiment
            .setup
            .params
            .joint_limit
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let plot = |e: Box<dyn std::error::Error>| anyhow::anyhow!("drawing a figure failed: {e}");
        written.extend(
            telesync_plot::fig4_trajectories(
                &out.join("fig4_trajectories"),
                &optimal_series,
                pid_series,
            )
            .map_err(plot)?,
        );
        written.extend(
            telesync_plot::fig5_errors(
                &out.join("fig5_errors"),
                &optimal_series,
                pid_series,
                transient,
            )
            .map_err(plot)?,
        );
        written.extend(
            telesync_plot::fig6_configurations(
                &out.join("fig6_configurations"),
                &optimal_series,
                pid_series,
            )
            .map_err(plot)?,
        );
        written.extend(
            telesync_plot::fig7_joints(
                &out.join("fig7_joints"),
                &optimal_series,
                pid_series,
                limit,
            )
            .map_err(plot)?,
        );
        let animation =
            telesync_plot::animation_svg(&out.join("animation"), &optimal_series, pid_series)
                .context("cannot write the animation")?;
        written.push(animation);
    }
    crate::outln!(
        "wrote {}",
        written
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
