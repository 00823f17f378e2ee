//! The lifecycle every device shares (after ros2_control's hardware interfaces): configure,
//! activate, deactivate, and a safe state that each device defines for itself.
//!
//! The runtime drives it: `configure` once at start-up (may open files, sockets, buses),
//! `activate` just before the first cycle, `deactivate` after the last, and `safe_state` whenever
//! the robot must stop doing anything risky (shut-down, a lost world, a fatal fault). A device
//! that fails to configure or activate is reported by name and the loop does not start.

use crate::clock::Nanos;
use crate::error::Error;

/// Lifecycle and error type common to every device role.
pub trait Device {
    /// The backend's error type.
    type Error: Error;

    /// Start-up: open and check the device. The default does nothing.
    fn configure(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }

    /// Just before the first cycle. The default does nothing.
    fn activate(&mut self, _now: Nanos) -> Result<(), Self::Error> {
        Ok(())
    }

    /// After the last cycle. The default does nothing.
    fn deactivate(&mut self, _now: Nanos) -> Result<(), Self::Error> {
        Ok(())
    }

    /// Puts the device in its safe state (a base stops, an arm holds, an EPM keeps its magnet,
    /// a MAV holds position); required, so every device says what safe means for it.
    fn safe_state(&mut self, now: Nanos) -> Result<(), Self::Error>;
}
