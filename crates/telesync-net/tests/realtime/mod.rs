//! What the on-line tests may assert about timing, and when the machine is to blame instead.
//!
//! A claim that holds only if the machine keeps time is checked, and when it fails it is judged
//! against the run's own record of how the machine kept time ([`RealTime`], from the nodes'
//! logs): if the machine stalled the run beyond the stated limit, the test prints why the claim
//! does not apply to this run and passes; otherwise the claim fails as any assertion. Waits are
//! bounded in the waiting process's own time ([`wait_exit`]): wall time less the time the
//! machine kept it waiting for a CPU, so that a loaded machine is waited for (up to a hard
//! bound, then reported) while a hang of our code fails.

use std::path::Path;
use std::process::{Child, ExitStatus};
use std::time::{Duration, Instant};

use telesync_net::nodes::robot::COMMAND_WAIT;
use telesync_net::params::OnlineScenario;
use telesync_net::report::Table;

/// As `assert!`, for a timing-dependent claim: returns the failure (for [`RealTime::judge`])
/// from the function it is in.
macro_rules! check {
    ($cond:expr, $($why:tt)+) => {
        if !$cond {
            return Err(format!($($why)+));
        }
    };
}
pub(crate) use check;

/// How long the threads of process `pid` have waited for a CPU, the longest of them: the time
/// Linux kept them runnable but not running (/proc/PID/task/*/schedstat, second field, ns).
/// Zero where Linux does not say, or once the process has gone.
pub fn cpu_wait(pid: u32) -> Duration {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return Duration::ZERO;
    };
    let waited = tasks.filter_map(|t| {
        let text = std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok()?;
        text.split_whitespace().nth(1)?.parse::<u64>().ok()
    });
    Duration::from_nanos(waited.max().unwrap_or(0))
}

/// How a wait for a process ended.
pub enum Exit {
    /// It exited.
    Exited(ExitStatus),
    /// The machine kept it from finishing: it ran past `hard` of wall time while its own time
    /// stayed within the limit. Says so.
    MachineTooSlow(String),
}

/// Waits for `child` (started at `start`) to exit. Its own time (wall time less its wait for a
/// CPU, [`cpu_wait`]) may not pass `limit`: past it, our code hung or is too slow, and this
/// fails. The wall time is bounded by `hard`: a child still within its own time there was held
/// back by the machine ([`Exit::MachineTooSlow`]).
pub fn wait_exit(child: &mut Child, start: Instant, limit: Duration, hard: Duration) -> Exit {
    let what = format!("process {}", child.id());
    let mut waited = Duration::ZERO;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return Exit::Exited(status);
        }
        // Read while it runs; once it has gone the last reading stands.
        waited = waited.max(cpu_wait(child.id()));
        let wall = start.elapsed();
        let own = wall.saturating_sub(waited);
        assert!(
            own < limit,
            "{what} did not finish within {limit:?} of its own time ({wall:.1?} of wall time, \
             {waited:.1?} of it waiting for a CPU)"
        );
        if wall > hard {
            return Exit::MachineTooSlow(format!(
                "the machine kept {what} waiting for a CPU {waited:.1?} of its {wall:.1?} \
                 (bound {hard:?}): the time limit of {limit:?} does not apply to this run"
            ));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// How the machine kept a run's time, from the nodes' own logs.
///
/// A stall is a tick on which the robot's loop (robot.csv `late_us`) or the controller's
/// (controller.csv `wake_late_ns`) woke later than the robot waits for its torque
/// (`COMMAND_WAIT` of a period): that tick's torque may then miss its deadline. The robot's
/// loop does little (it never overruns its period by itself), so its lateness is the machine's.
/// The machine kept the run's time if at most 1 % of its ticks stalled (the loops' wake-up
/// lateness p99 within the torque's wait), or if the run missed more deadlines than that many (then the
/// misses are the code's, not the machine's); and, for claims about the faults' timing
/// ([`Self::with_faults_on_time`], where the faults make the run miss deadlines), if teleop
/// injected every fault within one period of its time.
#[derive(Debug, Clone)]
pub struct RealTime {
    pub ticks: usize,
    pub stalled: usize,
    /// Deadlines the run missed (timing.json).
    pub missed: u64,
    /// The controller's wake-up lateness p99 (µs, timing.json).
    pub wake_late_p99_us: f64,
    /// The latest any fault was injected after its time (s, summary.json's `online.faults`).
    pub fault_late_s: f64,
    pub period_s: f64,
    /// Whether the faults' lateness is part of the condition.
    pub faults_timed: bool,
}

impl RealTime {
    /// The record of the run in `out` (its robot.csv, controller.csv, timing.json and
    /// summary.json).
    pub fn read(out: &Path, scenario: &Path) -> Self {
        let period_s = OnlineScenario::load(Some(scenario))
            .unwrap()
            .setup
            .params
            .period;
        let wait_us = COMMAND_WAIT * period_s * 1e6;
        let robot = Table::read(&out.join("robot.csv")).unwrap();
        let ctrl = Table::read(&out.join("controller.csv")).unwrap();
        let (rtick, rlate) = (robot.col("tick").unwrap(), robot.col("late_us").unwrap());
        let (ctick, clate) = (ctrl.col("tick").unwrap(), ctrl.col("wake_late_ns").unwrap());
        let mut stalled = vec![false; robot.rows.len()];
        for r in &robot.rows {
            stalled[r[rtick] as usize] |= r[rlate] > wait_us;
        }
        for r in &ctrl.rows {
            if let Some(s) = stalled.get_mut(r[ctick] as usize) {
                *s |= r[clate] / 1e3 > wait_us;
            }
        }
        let json = |name: &str| -> serde_json::Value {
            serde_json::from_str(&std::fs::read_to_string(out.join(name)).unwrap()).unwrap()
        };
        let timing = json("timing.json");
        let fault_late_s = json("summary.json")["online"]["faults"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|f| {
                let spec = f["fault"].as_str().unwrap();
                let at: f64 = spec
                    .split('@')
                    .nth(1)
                    .and_then(|s| s.split(':').next())
                    .and_then(|s| s.parse().ok())
                    .unwrap_or_else(|| panic!("no time in the fault {spec:?}"));
                f["at_s"].as_f64().unwrap() - at
            })
            .fold(0.0, f64::max);
        Self {
            ticks: robot.rows.len(),
            stalled: stalled.iter().filter(|s| **s).count(),
            missed: timing["missed_deadlines"].as_u64().unwrap(),
            wake_late_p99_us: timing["wake_late"]["p99_us"].as_f64().unwrap(),
            fault_late_s,
            period_s,
            faults_timed: false,
        }
    }

    /// The same record, for claims that hold only if every fault came on time.
    pub fn with_faults_on_time(self) -> Self {
        Self {
            faults_timed: true,
            ..self
        }
    }

    /// Most stalled ticks of a run that kept time: 1 %.
    pub fn stall_limit(&self) -> usize {
        self.ticks / 100
    }

    /// Why the machine did not keep the run's time, if it did not.
    pub fn broken(&self) -> Option<String> {
        // A run that missed more deadlines than the machine stalled ticks missed them itself;
        // faults make a run miss deadlines of their own.
        let stalls = self.stalled > self.stall_limit()
            && (self.faults_timed || self.stalled as u64 >= self.missed);
        let faults = self.faults_timed && self.fault_late_s > self.period_s;
        (stalls || faults).then(|| format!("the machine did not keep time: {self}"))
    }

    /// `claim`'s outcome: it holds; or it failed while the machine did not keep time, which is
    /// reported; or it failed on a machine that kept time, which fails the test.
    pub fn judge(&self, claim: &str, outcome: Result<(), String>) {
        println!("{claim}: {self}");
        let Err(failure) = outcome else { return };
        match self.broken() {
            Some(why) => println!("{why}: \"{claim}\" does not apply to this run ({failure})"),
            None => panic!("{claim}: {failure} (the machine is not to blame: {self})"),
        }
    }
}

impl std::fmt::Display for RealTime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "it stalled the loops past the torque's wait on {} of {} ticks (limit {}; the \
             controller's wake-up lateness p99 {:.0} µs), the run missed {} deadlines",
            self.stalled,
            self.ticks,
            self.stall_limit(),
            self.wake_late_p99_us,
            self.missed
        )?;
        if self.faults_timed {
            write!(
                f,
                ", and the latest fault came {:.1} ms late (limit {:.1} ms)",
                1e3 * self.fault_late_s,
                1e3 * self.period_s
            )?;
        }
        Ok(())
    }
}
