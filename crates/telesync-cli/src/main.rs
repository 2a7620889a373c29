//! `telesync`: master/slave teleoperation in which the slave keeps itself safe.

mod bench;
mod calibrate;
mod detect;
mod log;
mod model;
mod online;
mod run;
mod sweep;
mod urdf;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Prints a line on standard output. Once the reader has gone (`telesync run | head`), further
/// lines are dropped and the work goes on: the files are still written.
pub fn emit(line: std::fmt::Arguments) {
    use std::io::Write;
    use std::sync::atomic::Ordering;
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return;
    }
    if let Err(e) = writeln!(std::io::stdout().lock(), "{line}") {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("telesync: cannot write to standard output: {e}");
        }
        STDOUT_CLOSED.store(true, Ordering::Relaxed);
    }
}

/// `println!` through [`emit`].
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => { $crate::emit(format_args!($($arg)*)) };
}

#[derive(Parser)]
#[command(
    name = "telesync",
    version,
    about = "Master/slave robot synchronization with on-line obstacle avoidance (Portillo-Vélez et al.)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario (the paper's writing experiment by default): logs, summary.json and figures.
    Run {
        /// Scenario TOML; the embedded paper experiment if omitted.
        scenario: Option<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Skip the figures.
        #[arg(long)]
        no_figures: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Print the embedded default scenario (the paper's experiment), to copy and edit.
    Scenario,
    /// Kinematics and dynamics of a URDF chain at one state, as JSON.
    Model(model::ModelArgs),
    /// The links, joints and chains of a URDF as telesync reads them, and what it ignores.
    Urdf(urdf::UrdfArgs),
    /// Find obstacles in an image or a folder of frames.
    Detect(detect::DetectArgs),
    /// Write a camera calibration (pixel → workspace homography) as TOML.
    Calibrate(calibrate::CalibrateArgs),
    /// Run every method on many drawn scenarios (or merge shards): sweep.json, scenarios.csv, figures.
    Sweep(sweep::SweepArgs),
    /// Measure the speed of the controller, the dynamics, the vision and the whole experiment.
    Bench(bench::BenchArgs),
    /// On-line: the four nodes on loopback in real time (runs `telesync-net teleop`; see
    /// `telesync teleop --help`).
    #[command(disable_help_flag = true)]
    Teleop {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<std::ffi::OsString>,
    },
    /// On-line: one node, master, camera, robot or controller (runs `telesync-net node`).
    #[command(disable_help_flag = true)]
    Node {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<std::ffi::OsString>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            scenario,
            out,
            no_figures,
            quiet,
        } => run::run(scenario.as_deref(), &out, !no_figures, quiet),
        Command::Scenario => {
            outln!("{}", telesync_sim::scenario::PAPER_SCENARIO.trim_end());
            Ok(())
        }
        Command::Model(args) => model::model(&args),
        Command::Urdf(args) => urdf::urdf(&args),
        Command::Detect(args) => detect::detect(&args),
        Command::Calibrate(args) => calibrate::calibrate(&args),
        Command::Bench(args) => bench::bench(&args),
        Command::Sweep(args) => sweep::sweep(&args),
        Command::Teleop { args } => online::exec("teleop", &args),
        Command::Node { args } => online::exec("node", &args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("telesync: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
