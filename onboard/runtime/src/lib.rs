//! The runtime of every robot: one task model, one task graph described in the robot file, one
//! control loop (DESIGN.md, "Runtime").
//!
//! - [`task`]: the `Task` trait (configure from its section, activate, process, safe output)
//!   and the statically dispatched `TaskSet`.
//! - [`ports`], [`slots`]: typed ports, resolved to named slots allocated at start-up.
//! - [`graph`]: builds a graph from tasks and endpoints, checks it (producers, types, cycles)
//!   and orders its tasks.
//! - [`endpoint`], [`hardware`], [`ipc_ports`]: what the loop reads and writes: `hal` devices
//!   with their lifecycle, iceoryx2 subscriptions and publications.
//! - [`control_loop`]: the loop: read, tasks, write, record, statistics, deadline.
//! - [`record`]: record and replay of any graph, bit for bit.
//! - [`stats`], [`alloc_count`], [`events`], [`health`], [`helper`], [`rt`]: statistics, the
//!   counting allocator, events, the loop's health, helper threads, real-time set-up.
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod alloc_count;
pub mod assemble;
pub mod bench;
pub mod control_loop;
pub mod endpoint;
pub mod events;
pub mod graph;
pub mod hardware;
pub mod health;
pub mod ipc_ports;
pub mod ports;
pub mod record;
pub mod rt;
pub mod rt_log;
pub mod slots;
pub mod stats;
pub mod task;

/// Helper threads beside the loop (defined with the iceoryx2 set-up they mostly need).
pub use ipc::helper;

pub use control_loop::ControlLoop;
pub use endpoint::{Endpoint, EndpointError};
pub use events::{Event, EventKind};
pub use graph::{Graph, GraphBuilder, GraphError};
pub use health::LoopHealth;
pub use ports::{Input, InputList, Io, Output, PortBinder};
pub use slots::{Signal, SlotRef};
pub use task::{BuildContext, ConfigIssue, Context, Fault, Task, TaskSet};

/// Crates the [`task_set!`] macro expands to, so its users need not depend on them.
#[doc(hidden)]
pub mod __reexport {
    pub use serde_json;
    pub use settings;
}
