//! Loop events (safe-state changes, faults, overruns, progress) passed out of the cycle without
//! allocating.
//!
//! A cycle pushes small `Copy` events into a fixed-capacity buffer; logging them (which formats
//! strings and allocates) happens outside the cycle: between cycles in lock-step, after the run
//! or on a drain in real time. Events name their source (a task or an endpoint) by index into the
//! graph's names.

use hal::{ErrorKind, Nanos};
use ipc::SafeReasons;

use crate::task::Fault;

/// Capacity of the event buffer between drains.
pub const EVENT_CAPACITY: usize = 64;

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EventKind {
    /// The safe state was entered or its reasons changed.
    SafeStateEntered {
        /// The reasons now.
        reasons: SafeReasons,
    },
    /// The safe state was left.
    SafeStateLeft,
    /// A step ran over its compute budget.
    BudgetOverrun {
        /// Its compute time, ns.
        compute_ns: u64,
    },
    /// A step could not be done; the safe output was written.
    TaskFault {
        /// Why.
        fault: Fault,
    },
    /// A device rejected a command or failed to read.
    DeviceFault {
        /// The error.
        kind: ErrorKind,
    },
    /// A plan was accepted.
    PlanAccepted {
        /// Plan number.
        plan_seq: u64,
        /// Waypoints.
        len: u32,
    },
    /// A goal was reached.
    GoalReached {
        /// Goal index.
        index: u32,
    },
    /// A task's own news (a state change, a retry): a fixed text and a number.
    Note {
        /// What happened.
        text: &'static str,
        /// A value that goes with it (NaN: none).
        value: f64,
    },
}

/// An event, when and where.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Controller time, ns.
    pub at_ns: Nanos,
    /// Index of the task or endpoint in the graph's source names.
    pub source: u16,
    /// What happened.
    pub kind: EventKind,
}

/// The events since the last drain; overflowing events are counted, not stored.
#[derive(Debug, Default)]
pub struct EventBuffer {
    events: heapless::Vec<Event, EVENT_CAPACITY>,
    dropped: u64,
}

impl EventBuffer {
    /// Adds an event.
    pub fn push(&mut self, e: Event) {
        if self.events.push(e).is_err() {
            self.dropped += 1;
        }
    }

    /// Events since the last clear.
    pub fn as_slice(&self) -> &[Event] {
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

/// Logs an event through the `log` facade (allocates: call outside the cycle). `names` are the
/// graph's source names; times are counted from `origin_ns`.
pub fn log_event(e: &Event, names: &[String], origin_ns: u64) {
    let t = e.at_ns.saturating_sub(origin_ns) as f64 * 1e-9;
    let who = names.get(e.source as usize).map_or("?", String::as_str);
    match e.kind {
        EventKind::SafeStateEntered { reasons } => {
            log::warn!("t={t:.3}s {who}: safe state ({reasons})")
        }
        EventKind::SafeStateLeft => log::info!("t={t:.3}s {who}: safe state left"),
        EventKind::BudgetOverrun { compute_ns } => log::debug!(
            "t={t:.3}s {who}: over budget: {:.1} us",
            compute_ns as f64 / 1e3
        ),
        EventKind::TaskFault { fault } => {
            log::error!("t={t:.3}s {who}: step failed ({fault}); safe output written")
        }
        EventKind::DeviceFault { kind } => log::warn!("t={t:.3}s {who}: device fault: {kind}"),
        EventKind::PlanAccepted { plan_seq, len } => {
            log::info!("t={t:.3}s {who}: plan {plan_seq} accepted ({len} waypoints)")
        }
        EventKind::GoalReached { index } => log::info!("t={t:.3}s {who}: goal {index} reached"),
        EventKind::Note { text, value } if value.is_nan() => log::info!("t={t:.3}s {who}: {text}"),
        EventKind::Note { text, value } => log::info!("t={t:.3}s {who}: {text} {value}"),
    }
}
