//! The run's clock: every node counts scenario time from one start instant, given as UNIX time so
//! that processes (and machines with synchronized clocks) agree on it, and waits on the
//! monotonic clock for absolute deadlines, so that a late tick does not shift the ones after it.

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// The sender's time-stamp: UNIX time (ns).
pub fn unix_ns() -> i64 {
    match SystemTime::now().duration_since(UNIX_EPOCH) {
        Ok(d) => d.as_nanos() as i64,
        Err(e) => -(e.duration().as_nanos() as i64),
    }
}

/// The end of a sleep spent spinning instead: long enough to cover the kernel's usual wake-up
/// delay, short enough to cost little CPU (2.5 % of a 2 ms period).
pub const SPIN: Duration = Duration::from_micros(50);

/// Scenario time t = 0 at one instant.
#[derive(Debug, Clone, Copy)]
pub struct RunClock {
    start: Instant,
}

impl RunClock {
    /// t = 0 now.
    pub fn now() -> Self {
        Self {
            start: Instant::now(),
        }
    }

    /// t = 0 at UNIX time `start_unix_ns` (ns), past or future, mapped once onto the monotonic
    /// clock.
    pub fn starting_at(start_unix_ns: i64) -> Self {
        let ahead = start_unix_ns - unix_ns();
        let now = Instant::now();
        let start = if ahead >= 0 {
            now + Duration::from_nanos(ahead as u64)
        } else {
            now.checked_sub(Duration::from_nanos((-ahead) as u64))
                .unwrap_or(now)
        };
        Self { start }
    }

    /// Scenario time now (s); negative before the start.
    pub fn time(&self) -> f64 {
        let now = Instant::now();
        if now >= self.start {
            (now - self.start).as_secs_f64()
        } else {
            -(self.start - now).as_secs_f64()
        }
    }

    /// The monotonic instant of scenario time `t` (s, ≥ 0).
    pub fn instant(&self, t: f64) -> Instant {
        self.start + Duration::from_secs_f64(t.max(0.0))
    }

    /// Sleeps until scenario time `t`, the last [`SPIN`] of it spinning on the clock (the
    /// kernel's wake-up after a sleep is late by tens of µs); returns how late it woke (s, ≥ 0).
    pub fn sleep_until(&self, t: f64) -> f64 {
        let deadline = self.instant(t);
        loop {
            let now = Instant::now();
            if now >= deadline {
                return (now - deadline).as_secs_f64();
            }
            let left = deadline - now;
            if left > SPIN {
                std::thread::sleep(left - SPIN);
            } else {
                std::hint::spin_loop();
            }
        }
    }

    /// The later of scenario time `t` and now, plus `wait` (s): the deadline of a wait that
    /// starts at `t`, or now if the loop is already late.
    pub fn wait_deadline(&self, t: f64, wait: f64) -> Instant {
        self.instant(t).max(Instant::now()) + Duration::from_secs_f64(wait.max(0.0))
    }
}

/// Asks the kernel to schedule this process's threads (this one and those it starts afterwards)
/// first-in-first-out at `priority` (1–99), ahead of ordinary work such as a compiler, as a
/// real-time control loop needs on a shared machine. Returns why not when it is not allowed
/// (it needs root or CAP_SYS_NICE); the node then runs with ordinary scheduling.
pub fn request_realtime(priority: i32) -> Result<(), String> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: sched_setscheduler on the calling thread (pid 0) with a valid sched_param.
    let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error().to_string())
    }
}
