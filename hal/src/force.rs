//! The force/torque sensor (an Optoforce on the arm's wrist).

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::device::Device;
use crate::reading::Reading;

/// Force and torque in the sensor frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Wrench {
    /// Force, N (x, y, z).
    pub force_n: [f64; 3],
    /// Torque, N m (x, y, z).
    pub torque_nm: [f64; 3],
}

/// A force/torque sensor. Its safe state is doing nothing (it only measures).
pub trait ForceSensor: Device {
    /// The latest wrench, with its status.
    fn read_wrench(&mut self, now: Nanos) -> Reading<Wrench>;

    /// Zeroes the sensor's offset at the current load.
    fn tare(&mut self) -> Result<(), Self::Error>;

    /// What the driver has counted (the default: nothing known).
    fn health(&self) -> SensorHealth {
        SensorHealth::default()
    }
}

/// What a force sensor's driver has seen: fault states and counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SensorHealth {
    /// No frame within the stale time.
    pub stale: bool,
    /// No frame within the lost time: the sensor fell silent.
    pub lost: bool,
    /// The sensor's status word reports a fault.
    pub status_fault: bool,
    /// The last faulty status word.
    pub last_status: u32,
    /// Frames decoded.
    pub frames: u64,
    /// Frames of the sensor's id that did not decode (wrong length).
    pub bad_frames: u64,
    /// Times the sample counter jumped.
    pub counter_gaps: u64,
    /// Samples the jumps skipped.
    pub frames_missed: u64,
    /// Entries into a faulty status.
    pub status_faults: u64,
    /// Times the sensor fell silent.
    pub silences: u64,
    /// Errors the bus reported (corrupted frames, overruns).
    pub bus_errors: u64,
    /// Tares done.
    pub tares: u64,
}
