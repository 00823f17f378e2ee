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
}
