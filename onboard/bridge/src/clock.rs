//! The bridge's two clocks: the wall clock for the latency stamps that cross computers, and a
//! monotonic one for the rate limits.

use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// The wall clock, ns since the UNIX epoch (0 if the clock is before it).
pub fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// ns since `start`, monotonic.
pub fn since_ns(start: Instant) -> u64 {
    start.elapsed().as_nanos() as u64
}
