//! The fixed-rate runtime: periods, budgets, absolute-deadline sleeping, and statistics.

pub mod histogram;
pub mod stats;
pub mod stopwatch;

pub use histogram::LatencyHistogram;
pub use stats::{LoopStats, StatsSummary, TaskStats};
pub use stopwatch::Stopwatch;

use hal::Nanos;

/// A task's place in the static task list.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TaskSlot {
    /// Name, for statistics and logs.
    pub name: &'static str,
    /// The task runs every `divisor`-th cycle.
    pub divisor: u32,
    /// Compute budget, ns.
    pub budget_ns: Nanos,
}

impl TaskSlot {
    /// True when the task runs in cycle `cycle`.
    pub fn due(&self, cycle: u64) -> bool {
        self.divisor <= 1 || cycle.is_multiple_of(self.divisor as u64)
    }
}
