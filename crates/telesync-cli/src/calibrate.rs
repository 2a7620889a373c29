//! `telesync calibrate`: a calibration TOML from point pairs or from the simulated camera's view.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use telesync_vision::{Calibration, PointPair};

use crate::model::parse_list;

#[derive(Args)]
pub struct CalibrateArgs {
    /// A pixel/workspace pair "u,v,x,y" (pixels; metres); four or more.
    #[arg(long = "point", allow_hyphen_values = true)]
    points: Vec<String>,
    /// Instead of points: the simulated camera's view "width,height,center_x,center_y,pixels_per_m"
    /// (the default scenario's is 640,480,0,-0.225,640).
    #[arg(long, allow_hyphen_values = true, conflicts_with = "points")]
    view: Option<String>,
    /// Output file.
    #[arg(long)]
    out: PathBuf,
}

pub fn calibrate(args: &CalibrateArgs) -> Result<()> {
    let calibration = if let Some(view) = &args.view {
        let v = parse_list("view", view)?;
        if v.len() != 5 || v[0] < 1.0 || v[1] < 1.0 || v[4] <= 0.0 {
            bail!("--view needs width,height,center_x,center_y,pixels_per_m with positive sizes and scale");
        }
        Calibration::for_view(v[0] as u32, v[1] as u32, [v[2], v[3]], v[4])
    } else {
        let mut pairs = Vec::new();
        for (i, text) in args.points.iter().enumerate() {
            let p = parse_list("point", text)?;
            if p.len() != 4 {
                bail!("--point {} ({text:?}): expected u,v,x,y", i + 1);
            }
            pairs.push(PointPair {
                pixel: [p[0], p[1]],
                workspace: [p[2], p[3]],
            });
        }
        Calibration::from_points(&pairs).map_err(anyhow::Error::msg)?
    };
    std::fs::write(&args.out, calibration.to_toml())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    crate::outln!("wrote {}", args.out.display());
    Ok(())
}
