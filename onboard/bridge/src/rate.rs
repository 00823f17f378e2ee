//! The per-service rate limit: a message goes out when at least one period has passed since the
//! last one that went out; the others are dropped (the station wants the newest, not a backlog).

/// A rate limiter over a clock the caller passes in (ns, monotonic), so that it is a pure step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateLimiter {
    period_ns: u64,
    last_ns: Option<u64>,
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
            last_ns: None,
        }
    }

    /// The shortest interval between two messages that go out, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Whether a message at `now_ns` goes out; if so, it becomes the last one that did. A clock
    /// that steps back (it should not) admits nothing until it has passed the last one again.
    pub fn admit(&mut self, now_ns: u64) -> bool {
        let ok = match self.last_ns {
            None => true,
            Some(last) => now_ns
                .checked_sub(last)
                .is_some_and(|d| d >= self.period_ns),
        };
        if ok {
            self.last_ns = Some(now_ns);
        }
        ok
    }
}
