//! Loop events (safe-state changes, overruns) passed out of the cycle without allocating.
//!
//! The cycle pushes small `Copy` events into a fixed-capacity queue; logging them (which
//! formats strings and allocates) happens outside the cycle: between cycles in lock-step, on a
//! drain thread in real time.

use hal::Nanos;

/// Capacity of the event queue per cycle batch.
pub const EVENT_CAPACITY: usize = 32;

/// Something the loop wants people to know.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LoopEvent {
    /// The safe state was entered or its reasons changed (`ipc::safe_reason` bits).
    SafeStateEntered {
        /// Controller time, ns.
        at_ns: Nanos,
        /// Reasons.
        reasons: u32,
    },
    /// The safe state was left.
    SafeStateLeft {
        /// Controller time, ns.
        at_ns: Nanos,
    },
    /// A plan was accepted.
    PlanAccepted {
        /// Controller time, ns.
        at_ns: Nanos,
        /// Plan number.
        plan_seq: u64,
        /// Waypoints.
        len: u32,
    },
    /// A goal was reached.
    GoalReached {
        /// Controller time, ns.
        at_ns: Nanos,
        /// Goal index.
        index: u32,
    },
    /// A task ran over its compute budget.
    BudgetOverrun {
        /// Controller time, ns.
        at_ns: Nanos,
        /// Index of the task in the task list.
        task: u8,
        /// Its compute time, ns.
        compute_ns: u64,
    },
    /// The base rejected a command.
    BaseFault {
        /// Controller time, ns.
        at_ns: Nanos,
        /// The error.
        kind: hal::ErrorKind,
    },
}

/// The events of one cycle; overflowing events are counted, not stored.
#[derive(Debug, Default)]
pub struct EventBuffer {
    events: heapless::Vec<LoopEvent, EVENT_CAPACITY>,
    dropped: u64,
}

impl EventBuffer {
    /// Adds an event.
    pub fn push(&mut self, e: LoopEvent) {
        if self.events.push(e).is_err() {
            self.dropped += 1;
        }
    }

    /// Events since the last drain.
    pub fn as_slice(&self) -> &[LoopEvent] {
        &self.events
    }

    /// Events that did not fit, in total.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Forgets the stored events (after they were logged).
    pub fn clear(&mut self) {
        self.events.clear();
    }
}

/// Logs an event through the `log` facade (allocates: call outside the cycle).
pub fn log_event(e: &LoopEvent, task_names: &[&str]) {
    let s = |ns: Nanos| ns as f64 * 1e-9;
    match *e {
        LoopEvent::SafeStateEntered { at_ns, reasons } => {
            log::warn!(
                "t={:.3}s safe state: base stopped ({})",
                s(at_ns),
                describe_reasons(reasons)
            )
        }
        LoopEvent::SafeStateLeft { at_ns } => {
            log::info!("t={:.3}s safe state left: moving again", s(at_ns))
        }
        LoopEvent::PlanAccepted {
            at_ns,
            plan_seq,
            len,
        } => {
            log::info!(
                "t={:.3}s plan {plan_seq} accepted ({len} waypoints)",
                s(at_ns)
            )
        }
        LoopEvent::GoalReached { at_ns, index } => {
            log::info!("t={:.3}s goal {index} reached", s(at_ns))
        }
        LoopEvent::BudgetOverrun {
            at_ns,
            task,
            compute_ns,
        } => log::debug!(
            "t={:.3}s task {} over budget: {:.1} us",
            s(at_ns),
            task_names.get(task as usize).copied().unwrap_or("?"),
            compute_ns as f64 / 1e3
        ),
        LoopEvent::BaseFault { at_ns, kind } => {
            log::warn!("t={:.3}s drive base rejected command: {kind}", s(at_ns))
        }
    }
}

/// The safe-state reasons as words.
pub fn describe_reasons(reasons: u32) -> String {
    use ipc::safe_reason::*;
    let names = [
        (ODOMETRY, "odometry stale"),
        (PLANNER_LOST, "planner lost"),
        (OVERRUN, "repeated overruns"),
        (NO_PATH, "no path"),
        (BASE_FAULT, "base fault"),
    ];
    let v: Vec<&str> = names
        .iter()
        .filter(|(b, _)| reasons & b != 0)
        .map(|(_, n)| *n)
        .collect();
    v.join(", ")
}
