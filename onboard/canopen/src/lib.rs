//! CANopen (CiA 301) and CiA 402 drives, written once for the real drivers and the simulated
//! devices: sans-I/O state machines over `hal::can::CanFrame`s, fixed-size (`heapless`),
//! allocation-free and `no_std`, so they run inside the control loop and inside `sim_hal`.
//!
//! - [`nmt`], [`heartbeat`], [`sync`], [`emcy`]: the network services (CiA 301 §7.2.5-7.2.8).
//! - [`od`]: the object dictionary; [`sdo`]: expedited and segmented SDO, client and server,
//!   abort codes; [`pdo`]: mappings and communication parameters; [`node`]: a device's side of
//!   all of them.
//! - [`cia402`]: the drive profile's objects, state machine, controlword and statusword.
//! - [`drive`]: the client-side CiA 402 drive driver of a control loop (bring-up, cyclic
//!   CSV/CSP, faults and recovery).
//! - [`io`]: the bounded transmit queue and receive pump over any `hal::can::CanBus`.
//!
//! # Why not an existing crate
//!
//! We looked at the CANopen crates on crates.io (as stored in the docs index, 2026):
//!
//! - `canopen-rs` (0.1-0.6 within months, one author, "early development, the API will change
//!   before 1.0"): `no_std` and allocation-free, with an object dictionary, SDO, PDO, NMT, SYNC
//!   and EMCY, but no CiA 402 drive profile, no heartbeat-consumer timeout in its early
//!   releases, and it pins `heapless` 0.8 where the workspace uses 0.9. Building the drive
//!   driver on a protocol core whose API changes every few weeks would bind us to its churn.
//! - `canopen_rust` 0.1.3: allocates (`hashbrown` maps for the dictionary, INI/EDS parsing at
//!   run time), 0.56 % documented.
//! - `oze-canopen` 0.2: a tokio/async master without an object dictionary; every SDO goes
//!   through an async mutex: not usable inside a cycle that never blocks.
//! - `canopen-tokio` 0.0.1-alpha: async, alpha.
//!
//! None fits allocation-free cyclic use with the CiA 402 profile, so this crate writes the
//! subset the robots need: the default SDO channel (no block transfer), the predefined
//! connection set, byte-aligned PDO mappings, heartbeat (no node guarding), no LSS or TIME.
//! Numbers from the standards cite CiA 301 (v4.2) and CiA 402 (IEC 61800-7-201) by section.
#![no_std]
#![warn(missing_docs)]

pub mod cia402;
pub mod cob;
pub mod drive;
pub mod emcy;
pub mod heartbeat;
pub mod io;
pub mod nmt;
pub mod node;
pub mod od;
pub mod pdo;
pub mod sdo;
pub mod sync;

pub use cob::NodeId;
pub use io::TxQueue;
