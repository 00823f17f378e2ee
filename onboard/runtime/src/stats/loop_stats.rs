//! Always-on loop statistics: jitter, compute time per task and per cycle, deadline misses,
//! budget overruns and allocations per cycle.

use serde::Serialize;

use super::histogram::LatencyHistogram;

/// Statistics of one task.
#[derive(Debug, Clone, Default)]
pub struct TaskStats {
    /// Compute time, ns.
    pub compute: LatencyHistogram,
    /// Runs over budget.
    pub budget_overruns: u64,
}

/// Statistics of the loop.
#[derive(Debug, Clone, Default)]
pub struct LoopStats {
    /// Cycles run.
    pub cycles: u64,
    /// Wake-up lateness against the deadline, ns.
    pub jitter: LatencyHistogram,
    /// Compute time of the whole cycle (read, tasks, write), ns.
    pub compute: LatencyHistogram,
    /// Per task, in run order (allocated at start-up for the graph's tasks).
    pub tasks: Vec<TaskStats>,
    /// Cycles that ended after the next deadline.
    pub deadline_misses: u64,
    /// Current run of consecutive deadline misses.
    pub overrun_streak: u32,
    /// Most allocations in one cycle.
    pub alloc_per_cycle_max: u64,
    /// Allocations in all cycles.
    pub alloc_total: u64,
}

impl LoopStats {
    /// Statistics for a loop of `tasks` tasks (start-up).
    pub fn new(tasks: usize) -> Self {
        Self {
            tasks: vec![TaskStats::default(); tasks],
            ..Self::default()
        }
    }

    /// Records the end of a cycle.
    pub fn end_cycle(&mut self, jitter_ns: u64, compute_ns: u64, missed: bool, allocations: u64) {
        self.cycles += 1;
        self.jitter.record(jitter_ns);
        self.compute.record(compute_ns);
        if missed {
            self.deadline_misses += 1;
            self.overrun_streak = self.overrun_streak.saturating_add(1);
        } else {
            self.overrun_streak = 0;
        }
        self.alloc_per_cycle_max = self.alloc_per_cycle_max.max(allocations);
        self.alloc_total += allocations;
    }

    /// A summary for JSON output (allocates: call outside the loop).
    pub fn summary(&self, task_names: &[&str], budgets_ns: &[u64]) -> StatsSummary {
        let us = |ns: u64| ns as f64 / 1e3;
        StatsSummary {
            cycles: self.cycles,
            deadline_misses: self.deadline_misses,
            alloc_per_cycle_max: self.alloc_per_cycle_max,
            alloc_total: self.alloc_total,
            jitter_us: Percentiles {
                p50: us(self.jitter.quantile(0.5)),
                p99: us(self.jitter.quantile(0.99)),
                p999: Some(us(self.jitter.quantile(0.999))),
                max: us(self.jitter.max()),
            },
            compute_us: Percentiles {
                p50: us(self.compute.quantile(0.5)),
                p99: us(self.compute.quantile(0.99)),
                p999: None,
                max: us(self.compute.max()),
            },
            tasks: task_names
                .iter()
                .zip(budgets_ns)
                .zip(self.tasks.iter())
                .map(|((name, budget), t)| TaskSummary {
                    name: (*name).to_string(),
                    runs: t.compute.count(),
                    budget_us: us(*budget),
                    budget_overruns: t.budget_overruns,
                    compute_us: Percentiles {
                        p50: us(t.compute.quantile(0.5)),
                        p99: us(t.compute.quantile(0.99)),
                        p999: None,
                        max: us(t.compute.max()),
                    },
                })
                .collect(),
        }
    }
}

/// Percentiles of a latency, µs.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.9th percentile, where reported.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p999: Option<f64>,
    /// Largest.
    pub max: f64,
}

/// One task's summary.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct TaskSummary {
    /// Task name.
    pub name: String,
    /// Times it ran.
    pub runs: u64,
    /// Budget, µs.
    pub budget_us: f64,
    /// Runs over budget.
    pub budget_overruns: u64,
    /// Compute time, µs.
    pub compute_us: Percentiles,
}

/// The loop statistics as printed in JSON.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct StatsSummary {
    /// Cycles run.
    pub cycles: u64,
    /// Cycles that ended after the next deadline.
    pub deadline_misses: u64,
    /// Most allocations in one cycle.
    pub alloc_per_cycle_max: u64,
    /// Allocations in all cycles.
    pub alloc_total: u64,
    /// Wake-up jitter.
    pub jitter_us: Percentiles,
    /// Cycle compute time.
    pub compute_us: Percentiles,
    /// Per task.
    pub tasks: Vec<TaskSummary>,
}
