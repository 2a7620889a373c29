//! The hand-off from Zenoh's receiving thread to a node's loop: Zenoh's callback pushes each
//! sample, stamped with its arrival time (UNIX ns), into a bounded ring; the loop takes them,
//! waiting until a deadline if none is in.
//!
//! A wait may start with a bounded spin: until `spin_until` the loop polls the ring (yielding the
//! processor between polls) instead of sleeping. On a virtual machine, waking a sleeping thread
//! on a halted processor costs tens of µs (the host must schedule the virtual processor again);
//! a loop that expects its message within a few tens of µs spins that long, and sleeps (on a
//! condition variable, woken by the callback) only after. The spin is bounded by the caller and
//! yields between polls, so a thread of the same real-time priority waiting for this processor
//! (Zenoh's receiving thread among them) runs at once.
//!
//! Full, the ring drops its oldest sample: a node reads the newest state, never a backlog.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::Instant;

use crate::clock::unix_ns;

/// A sample and when it arrived (UNIX ns).
#[derive(Debug, Clone, PartialEq)]
pub struct Arrival<T> {
    pub value: T,
    pub received_ns: i64,
}

struct Ring<T> {
    items: VecDeque<Arrival<T>>,
    /// Threads blocked on the condition variable.
    sleepers: usize,
}

struct Shared<T> {
    ring: Mutex<Ring<T>>,
    not_empty: Condvar,
    /// The ring's length, read without the lock while spinning.
    len: AtomicUsize,
    capacity: usize,
}

impl<T> Shared<T> {
    fn lock(&self) -> MutexGuard<'_, Ring<T>> {
        // A panic while holding the lock leaves the ring consistent (each operation is one
        // push or pop), so a poisoned lock is taken as it is.
        self.ring.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn pop(&self, ring: &mut Ring<T>) -> Option<Arrival<T>> {
        let a = ring.items.pop_front();
        self.len.store(ring.items.len(), Ordering::Release);
        a
    }
}

/// The pushing end, held by Zenoh's callback.
pub struct ArrivalSender<T> {
    shared: Arc<Shared<T>>,
}

/// The taking end, held by the node's loop.
pub struct Arrivals<T> {
    shared: Arc<Shared<T>>,
}

/// A ring holding at most `capacity` (≥ 1) samples.
pub fn arrivals<T>(capacity: usize) -> (ArrivalSender<T>, Arrivals<T>) {
    let capacity = capacity.max(1);
    let shared = Arc::new(Shared {
        ring: Mutex::new(Ring {
            items: VecDeque::with_capacity(capacity),
            sleepers: 0,
        }),
        not_empty: Condvar::new(),
        len: AtomicUsize::new(0),
        capacity,
    });
    (
        ArrivalSender {
            shared: shared.clone(),
        },
        Arrivals { shared },
    )
}

impl<T> ArrivalSender<T> {
    /// Stamps `value` with the time now and pushes it, dropping the oldest sample if full.
    pub fn push(&self, value: T) {
        self.push_at(value, unix_ns());
    }

    /// Pushes `value` as arrived at `received_ns` (UNIX ns).
    pub fn push_at(&self, value: T, received_ns: i64) {
        let s = &self.shared;
        let wake = {
            let mut ring = s.lock();
            if ring.items.len() >= s.capacity {
                ring.items.pop_front();
            }
            ring.items.push_back(Arrival { value, received_ns });
            s.len.store(ring.items.len(), Ordering::Release);
            ring.sleepers > 0
        };
        if wake {
            s.not_empty.notify_one();
        }
    }
}

impl<T> Arrivals<T> {
    /// The oldest sample in the ring, if any.
    pub fn try_take(&self) -> Option<Arrival<T>> {
        let s = &self.shared;
        if s.len.load(Ordering::Acquire) == 0 {
            return None;
        }
        s.pop(&mut s.lock())
    }

    /// The oldest sample in the ring, waiting for one until `deadline`: polling until
    /// `spin_until` (clamped to the deadline), sleeping after. `None` once the deadline passed.
    pub fn take_before(&self, deadline: Instant, spin_until: Instant) -> Option<Arrival<T>> {
        let spin_until = spin_until.min(deadline);
        loop {
            if let Some(a) = self.try_take() {
                return Some(a);
            }
            if Instant::now() >= spin_until {
                break;
            }
            std::thread::yield_now();
        }
        let s = &self.shared;
        let mut ring = s.lock();
        loop {
            if let Some(a) = s.pop(&mut ring) {
                return Some(a);
            }
            let now = Instant::now();
            if now >= deadline {
                return None;
            }
            ring.sleepers += 1;
            let (r, _) = s
                .not_empty
                .wait_timeout(ring, deadline - now)
                .unwrap_or_else(|e| e.into_inner());
            ring = r;
            ring.sleepers -= 1;
        }
    }

    /// Samples in the ring now.
    pub fn len(&self) -> usize {
        self.shared.len.load(Ordering::Acquire)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// How long this thread has waited for a CPU (/proc/thread-self/schedstat, second field);
    /// zero where Linux does not say.
    fn cpu_wait() -> Duration {
        let text = std::fs::read_to_string("/proc/thread-self/schedstat").unwrap_or_default();
        let ns = text.split_whitespace().nth(1).and_then(|x| x.parse().ok());
        Duration::from_nanos(ns.unwrap_or(0))
    }

    /// That a wait of `waited` (in which the machine kept the waiting threads from a CPU for
    /// `held_back`) ended before `bound`: when only the machine's share carried it past, this
    /// says so instead of failing.
    fn assert_ended_within(waited: Duration, held_back: Duration, bound: Duration) {
        if waited >= bound && waited.saturating_sub(held_back) < bound {
            println!(
                "the machine kept the threads waiting for a CPU {held_back:?} of {waited:?}: \
                 the bound of {bound:?} does not apply to this wait"
            );
            return;
        }
        assert!(
            waited < bound,
            "{waited:?} (the machine held back {held_back:?})"
        );
    }

    #[test]
    fn samples_come_out_in_order_with_their_arrival_times() {
        let (tx, rx) = arrivals(4);
        tx.push_at(1, 10);
        tx.push_at(2, 20);
        assert_eq!(rx.len(), 2);
        assert_eq!(
            rx.try_take(),
            Some(Arrival {
                value: 1,
                received_ns: 10
            })
        );
        assert_eq!(
            rx.try_take(),
            Some(Arrival {
                value: 2,
                received_ns: 20
            })
        );
        assert_eq!(rx.try_take(), None);
    }

    #[test]
    fn a_full_ring_drops_its_oldest_sample() {
        let (tx, rx) = arrivals(2);
        for v in 1..=3 {
            tx.push_at(v, v as i64);
        }
        assert_eq!(rx.try_take().map(|a| a.value), Some(2));
        assert_eq!(rx.try_take().map(|a| a.value), Some(3));
        assert!(rx.is_empty());
    }

    #[test]
    fn an_empty_ring_returns_nothing_at_the_deadline_spinning_or_sleeping() {
        let (_tx, rx) = arrivals::<u32>(2);
        for spin in [
            Duration::ZERO,
            Duration::from_millis(20),
            Duration::from_secs(5),
        ] {
            let (start, held) = (Instant::now(), cpu_wait());
            let deadline = start + Duration::from_millis(20);
            assert_eq!(rx.take_before(deadline, start + spin), None);
            let waited = start.elapsed();
            assert!(waited >= Duration::from_millis(20), "{waited:?}");
            // The spin is clamped to the deadline: a spin of 5 s ends with it.
            assert_ended_within(waited, cpu_wait() - held, Duration::from_secs(2));
        }
    }

    #[test]
    fn a_sleeping_taker_is_woken_by_a_push_from_another_thread() {
        let (tx, rx) = arrivals(2);
        let (start, held) = (Instant::now(), cpu_wait());
        let pusher = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(30));
            tx.push(7u32);
            // A new thread's count starts at its creation.
            (tx, cpu_wait())
        });
        // No spin, a deadline far away: only the push can end the wait early.
        let got = rx.take_before(start + Duration::from_secs(10), start);
        let (waited, held) = (start.elapsed(), cpu_wait() - held);
        assert_eq!(got.map(|a| a.value), Some(7));
        let (_tx, pusher_held) = pusher.join().unwrap();
        assert_ended_within(waited, held + pusher_held, Duration::from_secs(5));
    }

    #[test]
    fn a_spinning_taker_sees_a_push_from_another_thread() {
        let (tx, rx) = arrivals(2);
        let (start, held) = (Instant::now(), cpu_wait());
        let pusher = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(5));
            tx.push(9u32);
            // A new thread's count starts at its creation.
            (tx, cpu_wait())
        });
        let far = start + Duration::from_secs(10);
        let got = rx.take_before(far, far);
        let (waited, held) = (start.elapsed(), cpu_wait() - held);
        assert_eq!(got.map(|a| a.value), Some(9));
        let (_tx, pusher_held) = pusher.join().unwrap();
        assert_ended_within(waited, held + pusher_held, Duration::from_secs(5));
    }
}
