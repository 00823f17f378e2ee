//! Always-on statistics: period jitter, compute time per task and per cycle, deadline misses,
//! budget overruns and allocations per cycle.

pub mod histogram;
pub mod loop_stats;
pub mod stopwatch;

pub use histogram::LatencyHistogram;
pub use loop_stats::{LoopStats, Percentiles, StatsSummary, TaskStats, TaskSummary};
pub use stopwatch::{MonotonicStopwatch, Stopwatch};
