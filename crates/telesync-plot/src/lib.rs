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
//! PNGs are drawn into an RGB buffer and encoded with the `image` crate the workspace already
//! builds, so plotters' own image encoder (a second `image` and `png`) is not needed.

#[macro_use]
mod style;
mod animation;
mod fig4;
mod fig5;
mod fig6;
mod fig7;
mod series;
pub mod sweep_figures;

pub use animation::animation_svg;
pub use fig4::fig4_trajectories;
pub use fig5::fig5_errors;
pub use fig6::fig6_configurations;
pub use fig7::fig7_joints;
pub use series::{Configuration, RunSeries};
