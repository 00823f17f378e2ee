//! The onboard real-time controller.
//!
//! One cycle reads every input through `hal` and the iceoryx2 ports, runs a static, ordered task
//! list, and writes every output; nothing in a cycle allocates, blocks or panics. The runtime
//! ([`runtime`]) keeps always-on statistics (period jitter, compute time per task and per cycle,
//! deadline misses, allocations per cycle) and sleeps to absolute deadlines on the `hal` clock.
//! The UGV task set ([`ugv`]) is the first task set; every run can be recorded and replayed bit
//! for bit ([`record`]).
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

pub mod alloc_count;
pub mod events;
pub mod formation;
pub mod ports;
pub mod record;
pub mod rt;
pub mod runtime;
pub mod ugv;
pub mod ugv_loop;
