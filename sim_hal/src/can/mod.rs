//! The simulated CAN bus and the CANopen devices on it, speaking the real frames so the real
//! drivers run against them: [`bus`] (timing, arbitration, faults), [`network`] (devices and
//! controller ports stepped by the world's clock), [`drive`] (a CiA 402 drive with [`motor`]
//! dynamics), [`hil`] (the bus reached from another process over iceoryx2).

pub mod bus;
pub mod drive;
pub mod hil;
pub mod motor;
pub mod network;
pub mod stats;
pub mod timing;

pub use bus::{BusConfig, NodeHandle, SimCanBus};
pub use drive::{SimDrive, SimDriveConfig};
pub use network::{SharedCanNetwork, SimCanDevice, SimCanNetwork, SimCanPort};
