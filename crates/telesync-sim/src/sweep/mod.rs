//! Randomized robustness sweeps: many drawn scenarios, every method on each.
//!
//! - [`distribution`]: the scenarios' distributions, reproducible from (seed, index);
//! - [`runner`]: the (scenario, method) runs on a thread pool, and shards K/N;
//! - [`results`]: one record per run, the per-method aggregates, the merge of shards.

pub mod distribution;
pub mod results;
pub mod runner;

pub use distribution::{draw, DrawnScenario};
pub use results::{MethodStats, Quantiles, RunRecord, SweepConfig, SweepResults};
pub use runner::{run_scenarios, run_sweep, Shard};
