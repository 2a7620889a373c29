//! `telesync detect`: obstacles in image files through a calibration.

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};
use clap::Args;
use serde_json::json;
use telesync_vision::{
    detect as find, frame_files, load_gray, Calibration, Detection, DetectorConfig, Threshold,
};

#[derive(Args)]
pub struct DetectArgs {
    /// An image file, or a folder of PNG/JPEG frames (taken in name order; the format is read
    /// from each file's content).
    path: PathBuf,
    /// Calibration TOML (see `telesync calibrate`).
    #[arg(long)]
    calibration: PathBuf,
    /// Fixed threshold 0-255; Otsu's if omitted.
    #[arg(long)]
    threshold: Option<u8>,
    /// Smallest blob kept (pixels).
    #[arg(long, default_value_t = 20)]
    min_area: u32,
    /// One JSON object per frame instead of text.
    #[arg(long)]
    json: bool,
}

fn print(file: &Path, detections: &[Detection], calibration: &Calibration, json: bool) {
    if json {
        let list: Vec<_> = detections
            .iter()
            .map(|d| json!({ "workspace_m": calibration.to_workspace(d.pixel), "pixel": d.pixel, "area_px": d.area }))
            .collect();
        crate::outln!(
            "{}",
            json!({ "file": file.display().to_string(), "detections": list })
        );
        return;
    }
    crate::outln!("{}: {} obstacle(s)", file.display(), detections.len());
    for d in detections {
        let w = calibration.to_workspace(d.pixel);
        crate::outln!(
            "  workspace ({:+.4}, {:+.4}) m  pixel ({:.2}, {:.2})  area {} px",
            w[0],
            w[1],
            d.pixel[0],
            d.pixel[1],
            d.area
        );
    }
}

/// Detects in every frame; a frame that cannot be read is reported and skipped, and the command
/// fails at the end if any was.
pub fn detect(args: &DetectArgs) -> Result<()> {
    let calibration = Calibration::load(&args.calibration)?;
    let config = DetectorConfig {
        threshold: args.threshold.map_or(Threshold::Otsu, Threshold::Fixed),
        min_area: args.min_area,
    };
    let files = frame_files(&args.path)?;
    let mut skipped = 0;
    for file in &files {
        match load_gray(file).and_then(|frame| find(&frame, &config)) {
            Ok(detections) => print(file, &detections, &calibration, args.json),
            Err(e) if files.len() == 1 => return Err(e.into()),
            Err(e) => {
                eprintln!("telesync: skipped {e}");
                skipped += 1;
            }
        }
    }
    if skipped > 0 {
        bail!(
            "{skipped} of {} frames could not be read (see above); the others were processed",
            files.len()
        );
    }
    Ok(())
}
