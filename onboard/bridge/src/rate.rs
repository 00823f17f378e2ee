//! The per-service rate limit, as the generic cell rate algorithm (GCRA, ITU-T I.371): messages go
//! out at most at the rate on average, with half a period of tolerance for jitter; the others are
//! dropped (the station wants the newest, not a backlog).
//!
//! The tolerance matters for a source at the limit's own rate (the camera at 15 Hz under a 15 Hz
//! limit): with a strict "a whole period since the last" rule, every frame that arrives a little
//! early is dropped (the loop makes frames on its 10 ms cycles, so they arrive up to 10 ms early).

/// A rate limiter over a clock the caller passes in (ns, monotonic), so that it is a pure step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimiter {
    period_ns: u64,
    /// The theoretical arrival time of the next message (GCRA's TAT), ns.
    next_ns: Option<u64>,
}

impl RateLimiter {
    /// At most `max_rate_hz` messages a second (a positive, finite rate: the bridge file's
    /// validation guarantees it; anything else admits everything).
    pub fn new(max_rate_hz: f64) -> Self {
        let period_ns = if max_rate_hz.is_finite() && max_rate_hz > 0.0 {
            // Rounded up, so that rounding can never let more than the rate through.
            (1e9 / max_rate_hz).ceil() as u64
        } else {
            0
        };
        Self {
            period_ns,
            next_ns: None,
        }
    }

    /// The mean interval between messages that go out at the most, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Whether a message at `now_ns` goes out: no earlier than half a period before its
    /// theoretical time, which then moves one period on (from now, after a silence). A clock that
    /// steps back (it should not) admits nothing until it has caught up again.
    pub fn admit(&mut self, now_ns: u64) -> bool {
        let tolerance = self.period_ns / 2;
        let ok = match self.next_ns {
            None => true,
            Some(next) => now_ns.saturating_add(tolerance) >= next,
        };
        if ok {
            let next = self.next_ns.map_or(now_ns, |n| n.max(now_ns));
            self.next_ns = Some(next + self.period_ns);
        }
        ok
    }
}
