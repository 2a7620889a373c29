//! The figures of an on-line run, drawn by `telesync-plot` as `telesync run` draws them: the
//! run's log rows are mapped onto a [`RunSeries`] (every `DECIMATION`-th tick, a snapshot of the
//! arm every `ANIMATION_INTERVAL` and at the closest approach), then figures 4-7 and the
//! animation are drawn into a temporary folder and renamed into the output folder.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use telesync_core::RobotData;
use telesync_plot::{Configuration, RunSeries};
use telesync_sim::scenario::ExperimentSetup;

pub use telesync_plot::{ANIMATION, FIGURES};
use telesync_plot::{ANIMATION_INTERVAL, FIGURE_DECIMATION};

/// One log row as the figures read it: task x-y of the target, tool and error (m), joints (rad),
/// clearance of each link (m).
pub struct FigureRow<'a> {
    pub t: f64,
    pub q: &'a [f64],
    pub target: &'a [f64],
    pub tool: &'a [f64],
    pub error: &'a [f64],
    pub clearance: &'a [f64],
}

/// Collects a [`RunSeries`] from the rows of a run, in time order.
pub struct SeriesBuilder {
    series: RunSeries,
    tick: usize,
    best: f64,
}

fn xy(v: &[f64]) -> [f64; 2] {
    [
        v.first().copied().unwrap_or(f64::NAN),
        v.get(1).copied().unwrap_or(0.0),
    ]
}

impl SeriesBuilder {
    pub fn new(label: &str, dof: usize) -> Self {
        Self {
            series: RunSeries {
                label: label.to_string(),
                q: vec![Vec::new(); dof],
                ..Default::default()
            },
            tick: 0,
            best: f64::INFINITY,
        }
    }

    /// Adds a row; `data` holds the forward kinematics at `row.q`, `setup` the true obstacles.
    pub fn push(&mut self, row: &FigureRow, data: &RobotData<f64>, setup: &ExperimentSetup) {
        let s = &mut self.series;
        if self.tick.is_multiple_of(FIGURE_DECIMATION) {
            s.t.push(row.t);
            s.target.push(xy(row.target));
            s.tool.push(xy(row.tool));
            s.error.push(xy(row.error));
            for (i, q) in row.q.iter().enumerate() {
                s.q[i].push(*q);
            }
        }
        self.tick += 1;
        let (link, clearance) =
            row.clearance
                .iter()
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |b, (i, &c)| if c < b.1 { (i, c) } else { b },
                );
        let snapshot = row.t + 1e-9 >= s.frames.len() as f64 * ANIMATION_INTERVAL;
        if clearance < self.best || snapshot {
            let mut chain = vec![[data.link_start[0].x, data.link_start[0].y]];
            chain.extend(data.link_end.iter().map(|p| [p.x, p.y]));
            let configuration = Configuration {
                t: row.t,
                chain,
                obstacles: setup
                    .obstacles
                    .iter()
                    .map(|o| {
                        let p = o.position(row.t);
                        ([p.x, p.y], o.radius)
                    })
                    .collect(),
                clearance,
                link: link + 1,
            };
            if snapshot {
                s.frames.push(configuration.clone());
            }
            if clearance < self.best {
                self.best = clearance;
                s.closest = Some(configuration);
            }
        }
    }

    pub fn finish(self) -> RunSeries {
        self.series
    }
}

/// Draws figures 4-7 and the animation of `series` into `dir`: into a temporary folder first,
/// then each file renamed into place, so that a failure leaves no complete-looking figure.
/// Returns the files written.
pub fn draw(setup: &ExperimentSetup, dir: &Path, series: &RunSeries) -> Result<Vec<PathBuf>> {
    let scratch = dir.join(".figures.partial");
    let _ = std::fs::remove_dir_all(&scratch);
    std::fs::create_dir_all(&scratch)
        .with_context(|| format!("cannot create {}", scratch.display()))?;
    let drawn = draw_into(setup, &scratch, series);
    let result = drawn.and_then(|files| {
        let mut written = Vec::new();
        for f in files {
            let name = f.file_name().context("a figure without a name")?;
            let to = dir.join(name);
            std::fs::rename(&f, &to).with_context(|| format!("cannot write {}", to.display()))?;
            written.push(to);
        }
        Ok(written)
    });
    let _ = std::fs::remove_dir_all(&scratch);
    result
}

fn draw_into(setup: &ExperimentSetup, dir: &Path, series: &RunSeries) -> Result<Vec<PathBuf>> {
    let limit = setup
        .params
        .joint_limit
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let plot = |e: Box<dyn std::error::Error>| anyhow!("drawing a figure failed: {e}");
    let mut files = Vec::new();
    files.extend(
        telesync_plot::fig4_trajectories(&dir.join(FIGURES[0]), series, None).map_err(plot)?,
    );
    files.extend(
        telesync_plot::fig5_errors(&dir.join(FIGURES[1]), series, None, setup.transient)
            .map_err(plot)?,
    );
    files.extend(
        telesync_plot::fig6_configurations(&dir.join(FIGURES[2]), series, None).map_err(plot)?,
    );
    files.extend(
        telesync_plot::fig7_joints(&dir.join(FIGURES[3]), series, None, limit).map_err(plot)?,
    );
    files.push(
        telesync_plot::animation_svg(&dir.join("animation"), series, None)
            .context("cannot write the animation")?,
    );
    Ok(files)
}
