//! Sweeps: reproducible from the seed whatever the number of threads, and shards that merge
//! into the unsharded sweep.

use telesync_sim::methods::Method;
use telesync_sim::sweep::{draw, run_scenarios, run_sweep, Shard, SweepConfig, SweepResults};

fn config(count: u64) -> SweepConfig {
    SweepConfig {
        count,
        seed: 7,
        methods: Method::available_all(),
        duration_s: 12.0,
    }
}

fn without_timing(r: &SweepResults) -> SweepResults {
    let mut r = r.clone();
    r.runs = r.runs.iter().map(|x| x.without_timing()).collect();
    for m in &mut r.methods {
        m.step_p50_ns = 0.0;
        m.step_p99_ns = 0.0;
        m.real_time_factor_p50 = 0.0;
    }
    r
}

#[test]
fn scenarios_are_reproducible_from_the_seed() {
    let a = draw(7, 3, 12.0).unwrap();
    let b = draw(7, 3, 12.0).unwrap();
    let c = draw(7, 4, 12.0).unwrap();
    let d = draw(8, 3, 12.0).unwrap();
    assert_eq!(a.toml, b.toml);
    assert_ne!(a.toml, c.toml);
    assert_ne!(a.toml, d.toml);
}

#[test]
fn results_do_not_depend_on_the_number_of_threads_and_shards_merge() {
    let config = config(4);
    let quiet = |_: u64, _: u64| {};
    let (one, _) = run_sweep(&config, Shard::WHOLE, 1, &quiet).unwrap();
    let (two, _) = run_sweep(&config, Shard::WHOLE, 2, &quiet).unwrap();
    for m in &one.methods {
        println!(
            "{}: {} scenarios, {} collisions, min clearance p50 {:.1} mm, max error p50 {:.2} mm, step p50 {:.1} µs",
            m.method,
            m.scenarios,
            m.collisions,
            1e3 * m.min_clearance_m.p50,
            1e3 * m.max_error_m.p50,
            m.step_p50_ns / 1e3
        );
    }
    assert!(one.is_complete());
    assert_eq!(without_timing(&one), without_timing(&two));
    let shards: Vec<SweepResults> = (1..=3)
        .map(|k| {
            run_sweep(&config, Shard { index: k, count: 3 }, 2, &quiet)
                .unwrap()
                .0
        })
        .collect();
    assert!(shards.iter().all(|s| !s.is_complete()));
    let merged = SweepResults::merge(shards).unwrap();
    assert!(merged.is_complete());
    assert_eq!(without_timing(&merged), without_timing(&one));
    // A listed selection (the way to rerun an earlier sweep's collisions) has the records of
    // the whole sweep for its scenarios, and merges with the rest like a shard.
    let (listed, _) = run_scenarios(&config, &[1, 3], 2, &quiet).unwrap();
    assert_eq!(listed.scenarios, [1, 3]);
    let expected: Vec<_> = one
        .runs
        .iter()
        .filter(|r| r.scenario == 1 || r.scenario == 3)
        .map(|r| r.without_timing())
        .collect();
    assert_eq!(without_timing(&listed).runs, expected);
    let (rest, _) = run_scenarios(&config, &[0, 2], 1, &quiet).unwrap();
    let merged = SweepResults::merge(vec![listed, rest]).unwrap();
    assert_eq!(without_timing(&merged), without_timing(&one));
}

#[test]
fn a_listed_scenario_beyond_the_sweep_is_refused() {
    let quiet = |_: u64, _: u64| {};
    let error = run_scenarios(&config(4), &[2, 4], 1, &quiet).unwrap_err();
    assert!(
        error.contains("scenario 4") && error.contains("0 to 3"),
        "{error}"
    );
}
