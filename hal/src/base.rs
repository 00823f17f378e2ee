//! The drive base: velocity commands out, odometry in.

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::device::Device;
use crate::reading::Reading;

/// A body-frame velocity command for a differential or tracked base (REP-103 `base_link`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VelocityCommand {
    /// Forward speed, m/s.
    pub linear_mps: f64,
    /// Yaw rate, rad/s, counter-clockwise positive.
    pub angular_radps: f64,
}

impl VelocityCommand {
    /// The command that stops the base.
    pub const STOP: Self = Self {
        linear_mps: 0.0,
        angular_radps: 0.0,
    };
}

/// Pose and twist of the base as integrated by its odometry, in the `odom` frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    /// x in the odom frame, m.
    pub x_m: f64,
    /// y in the odom frame, m.
    pub y_m: f64,
    /// Heading, rad, in (-pi, pi].
    pub yaw_rad: f64,
    /// Measured forward speed, m/s.
    pub linear_mps: f64,
    /// Measured yaw rate, rad/s.
    pub angular_radps: f64,
}

/// A drive base: read odometry before the tasks run, write a command after. Its safe state is
/// stopped.
pub trait DriveBase: Device {
    /// The latest odometry, with its status.
    fn read_odometry(&mut self, now: Nanos) -> Reading<Odometry>;

    /// Sends a velocity command; the base applies its own limits as well.
    fn command(&mut self, cmd: VelocityCommand, now: Nanos) -> Result<(), Self::Error>;
}
