//! A sweep's results: one record per scenario × method, and the per-method aggregates.

use serde::{Deserialize, Serialize};

use super::distribution::DrawnScenario;
use crate::methods::Method;
use crate::stats::percentile;
use crate::summary::RunSummary;

/// What defines a sweep: every shard of one sweep has the same.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepConfig {
    /// Scenarios in the whole sweep.
    pub count: u64,
    pub seed: u64,
    pub methods: Vec<Method>,
    /// Length of each run (s).
    pub duration_s: f64,
}

/// One run of one method on one scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub scenario: u64,
    pub method: Method,
    pub word: String,
    pub obstacles: usize,
    pub camera_latency_s: f64,
    /// Why the run could not finish; the other fields are then NaN/false.
    pub failure: Option<String>,
    pub collided: bool,
    pub first_collision_s: Option<f64>,
    /// Smallest true clearance over the links and the run (m); negative in collision.
    pub min_clearance_m: f64,
    /// Largest tracking error after the transient (m).
    pub max_error_m: f64,
    pub rms_error_m: f64,
    pub joint_limits_respected: bool,
    pub max_abs_tau_nm: f64,
    pub saturated_ticks: u64,
    pub rejected_steps: u64,
    pub constraints_relaxed_ticks: u64,
    /// Controller step time (ns): measured, so it varies from run to run.
    pub step_p50_ns: f64,
    pub step_p99_ns: f64,
    /// Wall time of the whole run on its worker thread (s): measured; on a loaded machine it
    /// includes the time the thread waited for a core.
    pub wall_s: f64,
}

impl RunRecord {
    /// The record of `method` on `drawn`: the numbers of its summary, or, for a run that could
    /// not finish, why, with NaN or false everywhere else (never counted as a success).
    pub fn new(drawn: &DrawnScenario, method: Method, outcome: Result<RunSummary, String>) -> Self {
        let unfinished = Self {
            scenario: drawn.index,
            method,
            word: drawn.word.clone(),
            obstacles: drawn.obstacles,
            camera_latency_s: drawn.latency_s,
            failure: None,
            collided: false,
            first_collision_s: None,
            min_clearance_m: f64::NAN,
            max_error_m: f64::NAN,
            rms_error_m: f64::NAN,
            joint_limits_respected: false,
            max_abs_tau_nm: f64::NAN,
            saturated_ticks: 0,
            rejected_steps: 0,
            constraints_relaxed_ticks: 0,
            step_p50_ns: f64::NAN,
            step_p99_ns: f64::NAN,
            wall_s: f64::NAN,
        };
        let s = match outcome {
            Ok(s) => s,
            Err(why) => {
                return Self {
                    failure: Some(why),
                    ..unfinished
                }
            }
        };
        Self {
            collided: s.collided,
            first_collision_s: s.first_collision_s,
            min_clearance_m: s
                .min_clearance_m
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min),
            max_error_m: s.max_error_m_after_transient,
            rms_error_m: s.rms_error_m_after_transient,
            joint_limits_respected: s.joint_limits_respected,
            max_abs_tau_nm: s.max_abs_tau_nm,
            saturated_ticks: s.saturated_ticks,
            rejected_steps: s.rejected_steps,
            constraints_relaxed_ticks: s.constraints_relaxed_ticks,
            step_p50_ns: s.controller_step_ns.p50,
            step_p99_ns: s.controller_step_ns.p99,
            wall_s: s.wall_s,
            ..unfinished
        }
    }

    /// The record without its measured step times, for comparisons across runs.
    pub fn without_timing(&self) -> Self {
        Self {
            step_p50_ns: 0.0,
            step_p99_ns: 0.0,
            wall_s: 0.0,
            ..self.clone()
        }
    }
}

/// Quantiles (nearest rank) of one quantity over a method's scenarios.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Quantiles {
    pub min: f64,
    pub p5: f64,
    pub p50: f64,
    pub p95: f64,
    pub max: f64,
}

impl Quantiles {
    fn of(mut values: Vec<f64>) -> Self {
        Self {
            min: percentile(&mut values, 0.0),
            p5: percentile(&mut values, 5.0),
            p50: percentile(&mut values, 50.0),
            p95: percentile(&mut values, 95.0),
            max: percentile(&mut values, 100.0),
        }
    }
}

/// One method over the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodStats {
    pub method: Method,
    /// Scenarios run to the end.
    pub scenarios: u64,
    /// Runs that could not finish (counted apart, never as successes).
    pub failed_runs: u64,
    pub collisions: u64,
    pub collision_rate: f64,
    /// Collisions among the scenarios where some method avoided the collision, and their rate.
    pub avoidable_collisions: u64,
    pub avoidable_collision_rate: f64,
    pub collided_scenarios: Vec<u64>,
    pub min_clearance_m: Quantiles,
    pub max_error_m: Quantiles,
    /// Runs where some joint reached its limit q*.
    pub joint_limit_violations: u64,
    pub max_abs_tau_nm: f64,
    /// Median over the runs of each run's p50 and p99 step time (ns).
    pub step_p50_ns: f64,
    pub step_p99_ns: f64,
    /// Median over the runs of simulated time / wall time of the run on its thread (measured).
    pub real_time_factor_p50: f64,
    pub constraints_relaxed_ticks: u64,
    pub rejected_steps: u64,
}

/// The whole sweep (or one shard of it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepResults {
    pub config: SweepConfig,
    /// Scenario indices run, sorted.
    pub scenarios: Vec<u64>,
    pub methods: Vec<MethodStats>,
    /// Scenarios where some method collided, sorted.
    pub collided_scenarios: Vec<u64>,
    pub runs: Vec<RunRecord>,
}

impl SweepResults {
    /// Aggregates `runs` (any order; sorted here by scenario, then method).
    pub fn aggregate(config: SweepConfig, mut runs: Vec<RunRecord>) -> Self {
        runs.sort_by_key(|r| (r.scenario, r.method));
        let mut scenarios: Vec<u64> = runs.iter().map(|r| r.scenario).collect();
        scenarios.dedup();
        let finished = |r: &&RunRecord| r.failure.is_none();
        // Scenarios where some method finished without collision.
        let avoidable: Vec<u64> = scenarios
            .iter()
            .copied()
            .filter(|&s| {
                runs.iter()
                    .any(|r| r.scenario == s && r.failure.is_none() && !r.collided)
            })
            .collect();
        let mut collided_scenarios: Vec<u64> = runs
            .iter()
            .filter(|r| r.collided)
            .map(|r| r.scenario)
            .collect();
        collided_scenarios.dedup();
        let methods = config
            .methods
            .iter()
            .map(|&method| {
                let mine: Vec<&RunRecord> = runs.iter().filter(|r| r.method == method).collect();
                let ok: Vec<&RunRecord> = mine.iter().copied().filter(finished).collect();
                let collided: Vec<u64> = ok
                    .iter()
                    .filter(|r| r.collided)
                    .map(|r| r.scenario)
                    .collect();
                let avoidable_runs = ok
                    .iter()
                    .filter(|r| avoidable.binary_search(&r.scenario).is_ok())
                    .count();
                let avoidable_hits = collided
                    .iter()
                    .filter(|s| avoidable.binary_search(s).is_ok())
                    .count();
                let rate = |k: usize, of: usize| if of == 0 { 0.0 } else { k as f64 / of as f64 };
                let mut p50: Vec<f64> = ok.iter().map(|r| r.step_p50_ns).collect();
                let mut p99: Vec<f64> = ok.iter().map(|r| r.step_p99_ns).collect();
                let mut speed: Vec<f64> = ok.iter().map(|r| config.duration_s / r.wall_s).collect();
                MethodStats {
                    method,
                    scenarios: ok.len() as u64,
                    failed_runs: (mine.len() - ok.len()) as u64,
                    collisions: collided.len() as u64,
                    collision_rate: rate(collided.len(), ok.len()),
                    avoidable_collisions: avoidable_hits as u64,
                    avoidable_collision_rate: rate(avoidable_hits, avoidable_runs),
                    min_clearance_m: Quantiles::of(ok.iter().map(|r| r.min_clearance_m).collect()),
                    max_error_m: Quantiles::of(ok.iter().map(|r| r.max_error_m).collect()),
                    collided_scenarios: collided,
                    joint_limit_violations: ok.iter().filter(|r| !r.joint_limits_respected).count()
                        as u64,
                    max_abs_tau_nm: ok.iter().map(|r| r.max_abs_tau_nm).fold(0.0, f64::max),
                    step_p50_ns: percentile(&mut p50, 50.0),
                    step_p99_ns: percentile(&mut p99, 50.0),
                    real_time_factor_p50: percentile(&mut speed, 50.0),
                    constraints_relaxed_ticks: ok.iter().map(|r| r.constraints_relaxed_ticks).sum(),
                    rejected_steps: ok.iter().map(|r| r.rejected_steps).sum(),
                }
            })
            .collect();
        Self {
            config,
            scenarios,
            methods,
            collided_scenarios,
            runs,
        }
    }

    /// Combines shards of one sweep: they must share the configuration and cover disjoint
    /// scenarios.
    pub fn merge(shards: Vec<SweepResults>) -> Result<Self, String> {
        let mut iter = shards.into_iter();
        let first = iter.next().ok_or("no shard to merge")?;
        let config = first.config.clone();
        let mut runs = first.runs;
        let mut seen: Vec<u64> = first.scenarios;
        for (k, shard) in iter.enumerate() {
            if shard.config != config {
                return Err(format!(
                    "shard {} is of another sweep: {:?} against {:?}",
                    k + 2,
                    shard.config,
                    config
                ));
            }
            for s in &shard.scenarios {
                if seen.contains(s) {
                    return Err(format!("scenario {s} is in more than one shard"));
                }
            }
            seen.extend(&shard.scenarios);
            runs.extend(shard.runs);
        }
        Ok(Self::aggregate(config, runs))
    }

    /// Whether every scenario 0..count is present with every method.
    pub fn is_complete(&self) -> bool {
        self.scenarios.len() as u64 == self.config.count
            && self.runs.len() == self.scenarios.len() * self.config.methods.len()
    }
}
