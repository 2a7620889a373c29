//! The figures of an on-line run, drawn by `telesync-plot` as `telesync run` draws them: the
//! run's log rows are folded into a [`RunSeries`] by [`telesync_plot::SeriesFolder`] (as
//! `telesync run` folds its ticks), then figures 4-7 and the animation are drawn into a
//! temporary folder and renamed into the output folder.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, Context, Result};
use telesync_plot::RunSeries;
use telesync_sim::scenario::ExperimentSetup;

pub use telesync_plot::{ANIMATION, FIGURES};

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
    telesync_plot::run_figures(dir, series, None, setup.transient, limit)
        .map_err(|e| anyhow!("drawing a figure failed: {e}"))
}
