//! Compute-time measurement for statistics.
//!
//! Statistics measure real CPU-side time even in lock-step simulation, where the `hal` clock
//! stands still during a cycle; they never feed back into task outputs, so determinism holds.

/// Reads a monotonic nanosecond counter for statistics only.
pub trait Stopwatch {
    /// Nanoseconds since an arbitrary origin.
    fn now_ns(&self) -> u64;
}

/// `CLOCK_MONOTONIC` through `std::time::Instant`'s origin-free cousin.
#[derive(Debug, Clone, Copy, Default)]
pub struct MonotonicStopwatch;

impl Stopwatch for MonotonicStopwatch {
    fn now_ns(&self) -> u64 {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
    }
}
