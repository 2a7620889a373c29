//! The paper's figures from telesync runs, drawn with plotters into PNG and SVG.
//!
//! - Figure 4 ([`fig4_trajectories`]): master target and slave tool paths.
//! - Figure 5 ([`fig5_errors`]): x and y synchronization errors against time.
//! - Figure 6 ([`fig6_configurations`]): the slave arm and the obstacle at the closest approach
//!   (optimal term on solid, off dashed).
//! - Figure 7 ([`fig7_joints`]): joint angles with the ±q* limits.
//! - [`animation_svg`]: the run as an animated SVG.
//!
//! One file a figure; `style` holds what they share (font, colours, axes ranges, and the
//! PNG + SVG writer). Text is set in DejaVu Sans, embedded, so figures need no system fonts.
//! PNGs are drawn into an RGB buffer and encoded with the `image` crate.

#[macro_use]
mod style;
mod animation;
mod fig4;
mod fig5;
mod fig6;
mod fig7;
mod series;
pub mod sweep_figures;

/// The stems of the paper's figures as every run writes them (each as .png and .svg), in the order
/// of [`fig4_trajectories`], [`fig5_errors`], [`fig6_configurations`], [`fig7_joints`].
pub const FIGURES: [&str; 4] = [
    "fig4_trajectories",
    "fig5_errors",
    "fig6_configurations",
    "fig7_joints",
];
/// The file [`animation_svg`] writes for a run.
pub const ANIMATION: &str = "animation.svg";
/// Ticks of a run's log between the points its figures keep (every 10 ms at the paper's period).
pub const FIGURE_DECIMATION: usize = 5;
/// Interval of the animation's snapshots (s).
pub const ANIMATION_INTERVAL: f64 = 0.1;

/// The files a run's figures take in its output folder: each of [`FIGURES`] as PNG and SVG, and
/// the [`ANIMATION`].
pub fn figure_files() -> impl Iterator<Item = String> {
    FIGURES
        .iter()
        .flat_map(|stem| [format!("{stem}.png"), format!("{stem}.svg")])
        .chain([ANIMATION.to_string()])
}

/// Removes from `dir` the files `names` that an earlier run wrote there (a missing one is
/// fine), so that a run that fails leaves none that look like its own. The error names the file.
pub fn remove_stale_outputs<S: AsRef<str>>(
    dir: &std::path::Path,
    names: impl IntoIterator<Item = S>,
) -> std::io::Result<()> {
    for name in names {
        let path = dir.join(name.as_ref());
        match std::fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(std::io::Error::new(
                    e.kind(),
                    format!("cannot remove the old {}: {e}", path.display()),
                ))
            }
        }
    }
    Ok(())
}

/// Draws every figure of a run into `dir`: [`FIGURES`] (each as .png and .svg), then the
/// [`ANIMATION`]. `pid` is the τ_O = 0 run drawn dashed beside `optimal`, if there is one;
/// `transient_s` the start left off Figure 5's scale (s); `joint_limit` the ±q* of Figure 7
/// (rad). Returns the files written, in that order.
pub fn run_figures(
    dir: &std::path::Path,
    optimal: &RunSeries,
    pid: Option<&RunSeries>,
    transient_s: f64,
    joint_limit: f64,
) -> Result<Vec<std::path::PathBuf>, Box<dyn std::error::Error>> {
    let mut written = fig4_trajectories(&dir.join(FIGURES[0]), optimal, pid)?;
    written.extend(fig5_errors(
        &dir.join(FIGURES[1]),
        optimal,
        pid,
        transient_s,
    )?);
    written.extend(fig6_configurations(&dir.join(FIGURES[2]), optimal, pid)?);
    written.extend(fig7_joints(
        &dir.join(FIGURES[3]),
        optimal,
        pid,
        joint_limit,
    )?);
    let animation = animation_svg(&dir.join(ANIMATION), optimal, pid)
        .map_err(|e| format!("cannot write the animation: {e}"))?;
    written.push(animation);
    Ok(written)
}

pub use animation::animation_svg;
pub use fig4::fig4_trajectories;
pub use fig5::fig5_errors;
pub use fig6::fig6_configurations;
pub use fig7::fig7_joints;
pub use series::{Configuration, RunSeries, SeriesFolder, TickRow};
