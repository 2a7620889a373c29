//! The master node: the master's joint readings at the control rate, from the scenario's
//! operator or replayed from a CSV of timed readings (`time_s,q1,q2,q3`).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::Args;

use super::{NodeArgs, NodeContext};
use crate::protocol::{Body, Joints, Topic};
use crate::transport::Outbox;

#[derive(Debug, Clone, Args)]
pub struct MasterArgs {
    #[command(flatten)]
    pub node: NodeArgs,
    /// Replay timed joint readings (CSV `time_s,q1,q2,q3`, header line first) instead of the
    /// scenario's operator.
    #[arg(long, value_name = "FILE")]
    pub replay: Option<PathBuf>,
}

/// Most rows a replay file may have (an hour at 1 kHz).
pub const MAX_REPLAY_ROWS: usize = 3_600_000;

/// Reads a replay CSV: rows of (time, three joint angles), times increasing.
pub fn read_replay(path: &Path) -> Result<Vec<(f64, [f64; 3])>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the replay {}", path.display()))?;
    let mut rows: Vec<(f64, [f64; 3])> = Vec::new();
    for (i, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let at = || format!("{}:{}", path.display(), i + 1);
        let values: Vec<f64> = line
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<Result<_, _>>()
            .with_context(|| format!("{}: expected numbers time_s,q1,q2,q3", at()))?;
        if values.len() != 4 || values.iter().any(|x| !x.is_finite()) {
            bail!("{}: expected 4 finite numbers time_s,q1,q2,q3", at());
        }
        if rows.last().is_some_and(|(t, _)| values[0] <= *t) {
            bail!("{}: times must increase", at());
        }
        if rows.len() >= MAX_REPLAY_ROWS {
            bail!("{}: more than {MAX_REPLAY_ROWS} rows", at());
        }
        rows.push((values[0], [values[1], values[2], values[3]]));
    }
    if rows.is_empty() {
        bail!("{}: no readings", path.display());
    }
    Ok(rows)
}

pub fn run(args: &MasterArgs) -> Result<()> {
    let mut ctx = NodeContext::start("master", &args.node)?;
    let replay = args.replay.as_deref().map(read_replay).transpose()?;
    let session = args.node.net.open()?;
    let net = &args.node.net;
    let mut out = Outbox::new(&session, &net.prefix, Topic::MasterJoints, net.token)?;
    out.mute = args.node.mute.clone();
    let setup = &ctx.scenario.setup;
    let h = setup.params.period;
    let mut q = setup.master_start();
    let mut next_row = 0;
    for k in 0..ctx.ticks {
        let t = k as f64 * h;
        ctx.clock.sleep_until(t);
        match &replay {
            Some(rows) => {
                while next_row < rows.len() && rows[next_row].0 <= t + 1e-9 {
                    q = rows[next_row].1;
                    next_row += 1;
                }
            }
            None => {
                if let Some(reading) = setup.operator.joints(t) {
                    q = reading;
                }
            }
        }
        let body = Body::MasterJoints {
            q: Joints::from_slice(&q),
        };
        if let Err(e) = out.send(t, body) {
            ctx.events.event(t, "send_failed", &format!("{e:#}"));
        }
    }
    ctx.events.event(ctx.clock.time(), "end", "");
    drop(session);
    Ok(())
}
