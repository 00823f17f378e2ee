//! A holonomic point robot (one member of the formation of annex A): measured position and
//! velocity in the world frame in, an acceleration command out. A team of robots is a set of
//! such devices, one per robot, so the same task graph runs on one real robot or on several
//! simulated ones.

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::device::Device;
use crate::reading::Reading;

/// A robot's measured state in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PointState {
    /// Position, m.
    pub p: [f64; 2],
    /// Velocity, m/s.
    pub v: [f64; 2],
}

/// One point robot. Its safe state is braking to rest.
pub trait PointRobot: Device {
    /// The measured state, with its status.
    fn read_state(&mut self, now: Nanos) -> Reading<PointState>;

    /// Commands the acceleration in the world frame, m/s²; the robot applies its own limits as
    /// well.
    fn command(&mut self, accel: [f64; 2], now: Nanos) -> Result<(), Self::Error>;
}
