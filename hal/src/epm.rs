//! The electro-permanent magnet (EPM) pulse driver of the MAV gripper.

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::device::Device;
use crate::reading::Reading;

/// What the EPM should become.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EpmCommand {
    /// Pulse to magnetize: the gripper holds.
    Magnetize,
    /// Pulse to demagnetize: the gripper releases.
    Demagnetize,
}

/// The magnet's state as the driver knows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum EpmState {
    /// Not known since power-up.
    #[default]
    Unknown,
    /// Magnetized (holding).
    Magnetized,
    /// Demagnetized (released).
    Demagnetized,
    /// A pulse is in progress.
    Pulsing,
    /// The driver reports a fault (for example the capacitor did not charge).
    Fault,
}

/// The driver's status.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EpmStatus {
    /// Magnet state.
    pub state: EpmState,
    /// Pulse capacitor voltage, V.
    pub capacitor_v: f32,
    /// Pulses fired since power-up.
    pub pulse_count: u32,
}

/// An EPM pulse driver. Its safe state is to keep the magnet as it is: no command.
pub trait EpmDriver: Device {
    /// Requests a pulse; returns `Busy` while one is in progress.
    fn request(&mut self, cmd: EpmCommand, now: Nanos) -> Result<(), Self::Error>;

    /// The latest status, with its status.
    fn read_status(&mut self, now: Nanos) -> Reading<EpmStatus>;
}
