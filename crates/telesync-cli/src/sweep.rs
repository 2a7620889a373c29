//! `telesync sweep`: every method on many drawn scenarios; `telesync sweep merge`: shards
//! into one sweep.
//!
//! Output (written under temporary names and renamed once complete, `sweep.json` last, so a
//! failed or interrupted sweep never leaves files that look complete): `sweep.json` (the
//! configuration, the per-method aggregates and every run's record), `scenarios.csv` (one row
//! per scenario × method), `scenarios/scenario-<i>.toml` for every scenario where some method
//! collided (`telesync run` reruns it), and the figures `clearance_cdf` and
//! `tracking_error_cdf` (PNG + SVG).

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use telesync_plot::sweep_figures::{clearance_cdf, tracking_error_cdf, MethodSample};
use telesync_sim::methods::Method;
use telesync_sim::sweep::{draw, run_scenarios, Shard, SweepConfig, SweepResults};

/// Largest `--count`.
pub const MAX_COUNT: u64 = 100_000;
/// Longest `--duration` (s).
pub const MAX_DURATION: f64 = 600.0;
/// Shortest `--duration` (s): the operator needs its hold, approach and some writing.
pub const MIN_DURATION: f64 = 10.0;
/// Most `--jobs`.
pub const MAX_JOBS: usize = 256;
/// Most shards.
pub const MAX_SHARDS: u64 = 10_000;

#[derive(Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub command: Option<SweepCommand>,
    /// Scenarios in the whole sweep.
    #[arg(long, default_value_t = 200)]
    pub count: u64,
    /// Seed of the scenario distribution.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Comma-separated methods (paper, closest_point, pid_only, potential_field, cbf); all
    /// that this build has if omitted.
    #[arg(long)]
    pub methods: Option<String>,
    /// Length of each run (s).
    #[arg(long, default_value_t = 30.0)]
    pub duration: f64,
    /// Worker threads; all cores if omitted.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only shard K of N (1-based), e.g. 3/8.
    #[arg(long)]
    pub shard: Option<String>,
    /// Run only these scenarios of the sweep (comma-separated indices, e.g. the collided ones
    /// of an earlier sweep: 0,53,98); their records are those of the whole sweep.
    #[arg(long, conflicts_with = "shard")]
    pub scenarios: Option<String>,
    /// Output folder.
    #[arg(long, default_value = "sweep-out")]
    pub out: PathBuf,
    /// Skip the figures.
    #[arg(long)]
    pub no_figures: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Subcommand)]
pub enum SweepCommand {
    /// Combine the shards' folders into one sweep.
    Merge {
        /// The shards' output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output folder of the merged sweep.
        #[arg(long, default_value = "sweep-out")]
        out: PathBuf,
        #[arg(long)]
        no_figures: bool,
    },
}

fn parse_methods(list: Option<&str>) -> Result<Vec<Method>> {
    let Some(list) = list else {
        return Ok(Method::available_all());
    };
    let mut methods = Vec::new();
    for key in list.split(',').map(str::trim).filter(|k| !k.is_empty()) {
        let m = Method::from_key(key).map_err(anyhow::Error::msg)?;
        if !m.available() {
            bail!("method {m} is not in this build: rebuild telesync with `--features cbf`");
        }
        if !methods.contains(&m) {
            methods.push(m);
        }
    }
    if methods.is_empty() {
        bail!("--methods lists no method");
    }
    Ok(methods)
}

fn parse_shard(text: Option<&str>) -> Result<Shard> {
    let Some(text) = text else {
        return Ok(Shard::WHOLE);
    };
    let (k, n) = text
        .split_once('/')
        .with_context(|| format!("--shard {text:?}: expected K/N, e.g. 3/8"))?;
    let k: u64 = k
        .trim()
        .parse()
        .with_context(|| format!("--shard {text:?}: K is not a number"))?;
    let n: u64 = n
        .trim()
        .parse()
        .with_context(|| format!("--shard {text:?}: N is not a number"))?;
    if !(1..=MAX_SHARDS).contains(&n) || !(1..=n).contains(&k) {
        bail!("--shard {text:?}: expected 1 ≤ K ≤ N ≤ {MAX_SHARDS}");
    }
    Ok(Shard { index: k, count: n })
}

/// The indices of `--scenarios` (each below `count`, at most [`MAX_COUNT`] of them), sorted
/// and without repeats.
fn parse_scenarios(text: &str, count: u64) -> Result<Vec<u64>> {
    let mut indices = Vec::new();
    for item in text.split(',').map(str::trim).filter(|k| !k.is_empty()) {
        let i: u64 = item
            .parse()
            .with_context(|| format!("--scenarios {text:?}: {item:?} is not an index"))?;
        if i >= count {
            bail!(
                "--scenarios {text:?}: scenario {i} is not in a sweep of --count {count} (0 to {})",
                count - 1
            );
        }
        indices.push(i);
    }
    indices.sort_unstable();
    indices.dedup();
    if indices.is_empty() {
        bail!("--scenarios lists no scenario");
    }
    Ok(indices)
}

/// Writes `contents` to `path` through a temporary file renamed at the end.
fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let tmp = path.with_extension("partial");
    std::fs::write(&tmp, contents).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

fn csv(results: &SweepResults) -> String {
    let mut out = String::from(
        "scenario,method,word,obstacles,camera_latency_s,failure,collided,first_collision_s,min_clearance_m,max_error_m,rms_error_m,joint_limits_respected,max_abs_tau_nm,saturated_ticks,rejected_steps,constraints_relaxed_ticks,step_p50_ns,step_p99_ns\n",
    );
    for r in &results.runs {
        out += &format!(
            "{},{},{},{},{:.4},{},{},{},{:.6},{:.6},{:.6},{},{:.4},{},{},{},{:.0},{:.0}\n",
            r.scenario,
            r.method,
            r.word,
            r.obstacles,
            r.camera_latency_s,
            r.failure.as_deref().unwrap_or("").replace([',', '\n'], ";"),
            r.collided,
            r.first_collision_s
                .map(|t| format!("{t:.3}"))
                .unwrap_or_default(),
            r.min_clearance_m,
            r.max_error_m,
            r.rms_error_m,
            r.joint_limits_respected,
            r.max_abs_tau_nm,
            r.saturated_ticks,
            r.rejected_steps,
            r.constraints_relaxed_ticks,
            r.step_p50_ns,
            r.step_p99_ns,
        );
    }
    out
}

/// Writes every output of `results` into `out`.
fn write_outputs(results: &SweepResults, out: &Path, figures: bool) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(out.join("scenarios"))
        .with_context(|| format!("cannot create the output folder {}", out.display()))?;
    let mut written = Vec::new();
    for &index in &results.collided_scenarios {
        let drawn = draw(results.config.seed, index, results.config.duration_s)?;
        let path = out.join("scenarios").join(format!("scenario-{index}.toml"));
        write_atomic(&path, drawn.toml.as_bytes())?;
        written.push(path);
    }
    let path = out.join("scenarios.csv");
    write_atomic(&path, csv(results).as_bytes())?;
    written.push(path);
    if figures {
        let sample = |f: fn(&telesync_sim::sweep::RunRecord) -> f64| -> Vec<MethodSample> {
            results
                .config
                .methods
                .iter()
                .map(|&m| MethodSample {
                    method: m.to_string(),
                    values: results
                        .runs
                        .iter()
                        .filter(|r| r.method == m)
                        .map(f)
                        .collect(),
                })
                .collect()
        };
        let plot = |e: Box<dyn std::error::Error>| anyhow::anyhow!("drawing a figure failed: {e}");
        written.extend(
            clearance_cdf(&out.join("clearance_cdf"), &sample(|r| r.min_clearance_m))
                .map_err(plot)?,
        );
        written.extend(
            tracking_error_cdf(&out.join("tracking_error_cdf"), &sample(|r| r.max_error_m))
                .map_err(plot)?,
        );
    }
    let path = out.join("sweep.json");
    write_atomic(
        &path,
        (serde_json::to_string_pretty(results)? + "\n").as_bytes(),
    )?;
    written.push(path);
    Ok(written)
}

fn print_table(results: &SweepResults) {
    crate::outln!(
        "{:<16} {:>5} {:>6} {:>9} {:>10} {:>10} {:>10} {:>8} {:>9} {:>9} {:>8} {:>8}",
        "method",
        "runs",
        "coll.",
        "avoidable",
        "clear p5",
        "clear p50",
        "err p95",
        "limits",
        "max |τ|",
        "step p50",
        "relaxed",
        "RT/run"
    );
    for m in &results.methods {
        crate::outln!(
            "{:<16} {:>5} {:>5.1}% {:>8.1}% {:>8.1}mm {:>8.1}mm {:>8.2}mm {:>8} {:>7.2}Nm {:>7.1}µs {:>8} {:>7.0}×",
            m.method.key(),
            m.scenarios,
            100.0 * m.collision_rate,
            100.0 * m.avoidable_collision_rate,
            1e3 * m.min_clearance_m.p5,
            1e3 * m.min_clearance_m.p50,
            1e3 * m.max_error_m.p95,
            m.joint_limit_violations,
            m.max_abs_tau_nm,
            m.step_p50_ns / 1e3,
            m.constraints_relaxed_ticks,
            m.real_time_factor_p50,
        );
        if m.failed_runs > 0 {
            crate::outln!("  {} runs of {} could not finish", m.failed_runs, m.method);
        }
    }
}

pub fn sweep(args: &SweepArgs) -> Result<()> {
    if let Some(SweepCommand::Merge {
        dirs,
        out,
        no_figures,
    }) = &args.command
    {
        return merge(dirs, out, !no_figures);
    }
    if !(1..=MAX_COUNT).contains(&args.count) {
        bail!("--count {}: expected 1 to {MAX_COUNT}", args.count);
    }
    if !(args.duration.is_finite() && (MIN_DURATION..=MAX_DURATION).contains(&args.duration)) {
        bail!(
            "--duration {}: expected {MIN_DURATION} to {MAX_DURATION} s",
            args.duration
        );
    }
    let jobs = match args.jobs {
        Some(j) if !(1..=MAX_JOBS).contains(&j) => bail!("--jobs {j}: expected 1 to {MAX_JOBS}"),
        Some(j) => j,
        None => std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .min(MAX_JOBS),
    };
    let shard = parse_shard(args.shard.as_deref())?;
    let config = SweepConfig {
        count: args.count,
        seed: args.seed,
        methods: parse_methods(args.methods.as_deref())?,
        duration_s: args.duration,
    };
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(0)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "sweep [{bar:40}] {pos}/{len} runs {elapsed_precise} eta {eta}",
        )
        .expect("a valid progress template")
        .progress_chars("=> "),
    );
    let started = std::time::Instant::now();
    let indices: Vec<u64> = match &args.scenarios {
        Some(list) => parse_scenarios(list, config.count)?,
        None => shard.scenarios(config.count).collect(),
    };
    let (results, _) = run_scenarios(&config, &indices, jobs, &|done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })
    .map_err(anyhow::Error::msg)?;
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    let runs = results.runs.len() as f64;
    crate::outln!(
        "{} scenarios × {} methods × {} s (seed {}, {}) on {jobs} threads: {wall:.1} s wall, {:.0}× real time overall",
        results.scenarios.len(),
        config.methods.len(),
        config.duration_s,
        config.seed,
        if args.scenarios.is_some() {
            "the scenarios listed".to_string()
        } else {
            format!("shard {}/{}", shard.index, shard.count)
        },
        runs * config.duration_s / wall
    );
    print_table(&results);
    let written = write_outputs(&results, &args.out, !args.no_figures)?;
    crate::outln!("wrote {} files into {}", written.len(), args.out.display());
    Ok(())
}

fn merge(dirs: &[PathBuf], out: &Path, figures: bool) -> Result<()> {
    let mut shards = Vec::with_capacity(dirs.len());
    for dir in dirs {
        let path = dir.join("sweep.json");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let shard: SweepResults = serde_json::from_str(&text)
            .map_err(|e| anyhow::anyhow!("{}:{}: {e}", path.display(), e.line()))?;
        shards.push(shard);
    }
    let merged = SweepResults::merge(shards).map_err(anyhow::Error::msg)?;
    if !merged.is_complete() {
        crate::outln!(
            "note: the merged shards hold {} of the sweep's {} scenarios",
            merged.scenarios.len(),
            merged.config.count
        );
    }
    print_table(&merged);
    let written = write_outputs(&merged, out, figures)?;
    crate::outln!("wrote {} files into {}", written.len(), out.display());
    Ok(())
}
