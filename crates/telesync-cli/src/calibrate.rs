//! `telesync calibrate`: a calibration TOML from point pairs or from the simulated camera's view.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use telesync_vision::{Calibration, PointPair, MAX_IMAGE_SIDE_PX};

use crate::model::number;

#[derive(Args)]
pub struct CalibrateArgs {
    /// A pixel/workspace pair "u,v,x,y" (pixels; metres); four or more.
    #[arg(long = "point", value_name = "U,V,X,Y", allow_hyphen_values = true,
          value_parser = point_pair)]
    points: Vec<[f64; 4]>,
    /// Instead of points: the simulated camera's view "width,height,center_x,center_y,pixels_per_m"
    /// (the default scenario's is 640,480,0,-0.225,640).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "points",
          value_delimiter = ',', value_parser = number)]
    view: Option<Vec<f64>>,
    /// Output file.
    #[arg(long)]
    out: PathBuf,
}

/// One `--point`: four comma-separated numbers (each entry as `--q`'s, see [`number`]).
fn point_pair(text: &str) -> Result<[f64; 4], String> {
    let values = text
        .split(',')
        .map(number)
        .collect::<Result<Vec<f64>, _>>()?;
    values
        .try_into()
        .map_err(|v: Vec<f64>| format!("expected 4 numbers u,v,x,y; got {}", v.len()))
}

/// A frame side given as a number: a whole number of pixels within the camera's bound.
fn side(name: &str, value: f64) -> Result<u32> {
    if value.fract() == 0.0 && (1.0..=MAX_IMAGE_SIDE_PX as f64).contains(&value) {
        return Ok(value as u32);
    }
    bail!(
        "--view: {name} = {value}: expected a whole number of pixels from 1 to {MAX_IMAGE_SIDE_PX}"
    )
}

fn from_view(v: &[f64]) -> Result<Calibration> {
    let &[width, height, center_x, center_y, pixels_per_m] = v else {
        bail!(
            "--view needs 5 numbers width,height,center_x,center_y,pixels_per_m; got {}",
            v.len()
        );
    };
    let (width, height) = (side("width", width)?, side("height", height)?);
    Calibration::for_view(width, height, [center_x, center_y], pixels_per_m).context("--view")
}

pub fn calibrate(args: &CalibrateArgs) -> Result<()> {
    let calibration = if let Some(view) = &args.view {
        from_view(view)?
    } else {
        let pairs: Vec<PointPair> = args
            .points
            .iter()
            .map(|&[u, v, x, y]| PointPair {
                pixel: [u, v],
                workspace: [x, y],
            })
            .collect();
        Calibration::from_points(&pairs)?
    };
    std::fs::write(&args.out, calibration.to_toml())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    crate::outln!("wrote {}", args.out.display());
    Ok(())
}
