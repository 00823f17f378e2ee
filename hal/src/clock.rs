//! The monotonic clock: the only source of time for control code.

/// Monotonic time in nanoseconds since an arbitrary, fixed origin.
pub type Nanos = u64;

/// Nanoseconds per second, for conversions.
pub const NANOS_PER_SEC: Nanos = 1_000_000_000;

/// A monotonic clock that can also wait for an absolute deadline.
///
/// In lock-step simulation `sleep_until` advances simulated time to the deadline at once; in real
/// time it sleeps with an absolute deadline (`clock_nanosleep(TIMER_ABSTIME)`), so periods do not
/// drift with the time spent computing.
pub trait Clock {
    /// The current time.
    fn now(&self) -> Nanos;

    /// Returns at (or as soon as possible after) `deadline`; returns at once when it has passed.
    fn sleep_until(&mut self, deadline: Nanos);
}

/// Seconds as nanoseconds, saturating at the range of [`Nanos`]; negative and NaN give 0.
pub fn secs_to_nanos(secs: f64) -> Nanos {
    if secs.is_nan() || secs <= 0.0 {
        0
    } else if secs >= (Nanos::MAX / NANOS_PER_SEC) as f64 {
        Nanos::MAX
    } else {
        (secs * NANOS_PER_SEC as f64) as Nanos
    }
}

/// Nanoseconds as seconds.
pub fn nanos_to_secs(ns: Nanos) -> f64 {
    ns as f64 / NANOS_PER_SEC as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_saturate_and_round_trip() {
        assert_eq!(secs_to_nanos(1.5), 1_500_000_000);
        assert_eq!(secs_to_nanos(-1.0), 0);
        assert_eq!(secs_to_nanos(f64::NAN), 0);
        assert_eq!(secs_to_nanos(1e30), Nanos::MAX);
        assert!((nanos_to_secs(2_500_000_000) - 2.5).abs() < 1e-12);
    }
}
