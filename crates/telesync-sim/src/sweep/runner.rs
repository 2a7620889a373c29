//! Runs a sweep (or one shard of it) over a pool of worker threads.
//!
//! Work items are (scenario, method) pairs; each run is deterministic (the plant, the encoders'
//! and the camera's noise are seeded by the scenario), and the records are gathered in item
//! order, so the results are the same whatever the number of threads (the step times, which
//! are measured, aside).

use rayon::prelude::*;

use super::distribution::{draw, DrawnScenario};
use super::results::{RunRecord, SweepConfig, SweepResults};
use crate::sensors::TruePositionCamera;
use crate::Experiment;

/// One shard K of N (1-based): the scenarios i with i mod N = K − 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 1, count: 1 };

    /// The scenario indices of this shard among `total`.
    pub fn scenarios(self, total: u64) -> impl Iterator<Item = u64> {
        (self.index - 1..total).step_by(self.count as usize)
    }
}

/// Runs one method on one drawn scenario.
fn run_one(drawn: &DrawnScenario, method: crate::methods::Method) -> RunRecord {
    let outcome = drawn
        .scenario
        .build()
        .map_err(|e| e.to_string())
        .and_then(|setup| {
            let experiment = Experiment::new(setup);
            let camera = &experiment.setup.camera;
            let mut camera = TruePositionCamera::new(camera.noise_m, camera.seed);
            experiment
                .run_method(method, &mut camera, &mut |_| Ok(()), &mut |_| {})
                .map_err(|e| e.to_string())
        });
    RunRecord::new(drawn, method, outcome)
}

/// Draws the shard's scenarios and runs every method on each, on `jobs` threads; `progress`
/// is called after each run with (runs done, runs in all). Returns the results and the drawn
/// scenarios (for their TOML).
pub fn run_sweep(
    config: &SweepConfig,
    shard: Shard,
    jobs: usize,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<(SweepResults, Vec<DrawnScenario>), String> {
    let indices: Vec<u64> = shard.scenarios(config.count).collect();
    run_scenarios(config, &indices, jobs, progress)
}

/// [`run_sweep`] on the scenarios `indices` of the sweep (each below `config.count`), such as
/// the ones an earlier sweep saw collide: their records are those of the whole sweep, and the
/// results merge with other disjoint selections like shards.
pub fn run_scenarios(
    config: &SweepConfig,
    indices: &[u64],
    jobs: usize,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<(SweepResults, Vec<DrawnScenario>), String> {
    if let Some(i) = indices.iter().find(|&&i| i >= config.count) {
        return Err(format!(
            "scenario {i} is not in a sweep of {} scenarios (0 to {})",
            config.count,
            config.count.saturating_sub(1)
        ));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| format!("cannot start {jobs} worker threads: {e}"))?;
    let drawn: Vec<DrawnScenario> = pool.install(|| {
        indices
            .par_iter()
            .map(|&i| draw(config.seed, i, config.duration_s).map_err(|e| e.to_string()))
            .collect::<Result<_, _>>()
    })?;
    let items: Vec<(usize, crate::methods::Method)> = (0..drawn.len())
        .flat_map(|s| config.methods.iter().map(move |&m| (s, m)))
        .collect();
    let total = items.len() as u64;
    let done = std::sync::atomic::AtomicU64::new(0);
    let runs: Vec<RunRecord> = pool.install(|| {
        items
            .par_iter()
            .map(|&(s, m)| {
                let record = run_one(&drawn[s], m);
                let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                progress(k, total);
                record
            })
            .collect()
    });
    Ok((SweepResults::aggregate(config.clone(), runs), drawn))
}
