//! The force/torque sensor (an Optoforce on the arm's wrist).

use crate::clock::Nanos;
use crate::error::Error;
use crate::reading::Reading;

/// Force and torque in the sensor frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Wrench {
    /// Force, N (x, y, z).
    pub force_n: [f64; 3],
    /// Torque, N m (x, y, z).
    pub torque_nm: [f64; 3],
}

/// A force/torque sensor.
pub trait ForceSensor {
    /// The backend's error type.
    type Error: Error;

    /// The latest wrench, with its status.
    fn read_wrench(&mut self, now: Nanos) -> Reading<Wrench>;

    /// Zeroes the sensor's offset at the current load.
    fn tare(&mut self) -> Result<(), Self::Error>;
}
