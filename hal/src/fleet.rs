//! A fleet of holonomic point robots (the formation of annex A): measured position and
//! velocity in the world frame, acceleration commands out.

use crate::clock::Nanos;
use crate::error::ErrorKind;
use crate::reading::Reading;

/// A robot's measured state in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointState {
    /// Position, m.
    pub p: [f64; 2],
    /// Velocity, m/s.
    pub v: [f64; 2],
}

/// The robots of a formation as devices.
pub trait PointFleet {
    /// Robot `i`'s measured state, with its status.
    fn read(&mut self, i: usize, now: Nanos) -> Reading<PointState>;
    /// Commands robot `i`'s acceleration in the world frame, m/s²; the robot applies its own
    /// limits as well.
    fn command(&mut self, i: usize, accel: [f64; 2], now: Nanos) -> Result<(), ErrorKind>;
}
