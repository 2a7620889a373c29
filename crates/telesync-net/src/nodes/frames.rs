//! The camera node's recorded mode: obstacle observations from a folder of image frames, taken
//! in name order through the same pipeline as `telesync detect` (grayscale, threshold, blobs,
//! the calibration's pixel → workspace map), one frame every 1/HZ s, each stamped when it was
//! read. A frame that cannot be read or detected is logged and skipped.

use std::path::{Path, PathBuf};

use anyhow::Result;
use telesync_vision::{
    detect, frame_files, load_gray, workspace_discs, Calibration, DetectorConfig,
};

use super::NodeContext;
use crate::protocol::{Body, Obstacle, Topic};
use crate::transport::{NetArgs, Outbox};

/// Highest frame rate the node accepts (Hz).
pub const MAX_RATE_HZ: f64 = 1000.0;

/// `HZ`, within 0 < HZ ≤ [`MAX_RATE_HZ`].
pub fn parse_rate(s: &str) -> Result<f64, String> {
    let x: f64 = s.parse().map_err(|_| format!("{s:?} is not a number"))?;
    if !(x.is_finite() && x > 0.0 && x <= MAX_RATE_HZ) {
        return Err(format!("{x}: expected 0 < HZ ≤ {MAX_RATE_HZ}"));
    }
    Ok(x)
}

/// The obstacles in one frame: centroids mapped to the workspace (z = 0), radius from the blob's
/// area at the calibration's scale, by the simulated vision camera's own
/// [`workspace_discs`].
pub fn observe(
    file: &Path,
    detector: &DetectorConfig,
    calibration: &Calibration,
) -> Result<Vec<Obstacle>, telesync_vision::VisionError> {
    let found = detect(&load_gray(file)?, detector)?;
    Ok(workspace_discs(calibration, &found)
        .map(|([x, y], radius)| Obstacle {
            position: [x, y, 0.0],
            radius,
        })
        .collect())
}

/// Publishes the frames of `dir` at `rate` Hz until they or the run's duration end.
pub fn publish(
    ctx: &mut NodeContext,
    net: &NetArgs,
    mute: &[(f64, f64)],
    dir: &Path,
    calibration: &Path,
    rate: f64,
    detector: &DetectorConfig,
) -> Result<()> {
    let calibration = Calibration::load(calibration)?;
    let files: Vec<PathBuf> = frame_files(dir)?;
    let session = net.open()?;
    let mut out = Outbox::new(&session, &net.prefix, Topic::Obstacles, net.token)?;
    out.mute = mute.to_vec();
    let duration = ctx.ticks as f64 * ctx.scenario.setup.params.period;
    ctx.events.event(
        ctx.clock.time(),
        "frames",
        &format!("{} frames from {} at {rate} Hz", files.len(), dir.display()),
    );
    for (j, file) in files.iter().enumerate() {
        let due = j as f64 / rate;
        if due >= duration {
            break;
        }
        ctx.clock.sleep_until(due);
        let stamp = ctx.clock.time();
        let name = file
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        match observe(file, detector, &calibration) {
            Ok(frame) => {
                if let Err(e) = out.send(stamp, Body::obstacles(&frame)) {
                    ctx.events.event(stamp, "send_failed", &format!("{e:#}"));
                    continue;
                }
                // Exact (round-trip) numbers: x y z radius per obstacle.
                let mut detail = format!("{name} {}", frame.len());
                for o in &frame {
                    let [x, y, z] = o.position;
                    detail += &format!(" {x} {y} {z} {}", o.radius);
                }
                ctx.events.event(stamp, "frame", &detail);
            }
            Err(e) => ctx
                .events
                .event(stamp, "frame_skipped", &format!("{name}: {e}")),
        }
    }
    Ok(())
}
