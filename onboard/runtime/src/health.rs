//! The loop's own slot `loop.health`: what the loop knows about itself that tasks may act on.

use serde::{Deserialize, Serialize};

/// The loop's state at the start of a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct LoopHealth {
    /// Consecutive deadline misses before this cycle. Always 0 in lock-step, where a slow cycle
    /// costs the simulated robot nothing and wall time must not leak into the outputs.
    pub overrun_streak: u32,
    /// Tasks whose last step faulted (bit i: the i-th task in run order; safe output written).
    pub faulted_tasks: u64,
}
