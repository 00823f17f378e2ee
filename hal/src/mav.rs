//! The micro air vehicle: setpoints out; pose, velocity, external force and mode in (world ENU).

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::device::Device;
use crate::reading::Reading;

/// The flight mode reported by the autopilot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum MavMode {
    /// Not reported yet.
    #[default]
    Unknown,
    /// Pilot in control.
    Manual,
    /// Holding position (the MAV's safe state).
    Hold,
    /// Following our setpoints.
    Offboard,
    /// Landing.
    Land,
}

/// A setpoint for the autopilot, world ENU.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MavSetpoint {
    /// Position, m.
    pub position_m: [f64; 3],
    /// Velocity feed-forward, m/s.
    pub velocity_mps: [f64; 3],
    /// Yaw, rad (ENU: 0 is east, counter-clockwise positive).
    pub yaw_rad: f64,
}

/// The MAV's state as estimated by its autopilot, world ENU.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MavState {
    /// Position, m.
    pub position_m: [f64; 3],
    /// Velocity, m/s.
    pub velocity_mps: [f64; 3],
    /// Attitude quaternion (w, x, y, z), body FLU to world ENU.
    pub attitude: [f64; 4],
    /// Estimated external force on the vehicle, N.
    pub external_force_n: [f64; 3],
    /// Flight mode.
    pub mode: MavMode,
    /// Motors armed.
    pub armed: bool,
}

/// What a task asks of the MAV besides setpoints: the autopilot's mode changes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum MavAction {
    /// Nothing.
    #[default]
    None,
    /// Offboard (guided) and armed: follow our setpoints.
    Engage,
    /// Land where it is.
    Land,
}

/// A request to the MAV's endpoint: carried out once each time `seq` changes, so a task writes
/// it every cycle without repeating the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MavRequest {
    /// Bumped for each new request.
    pub seq: u32,
    /// What to do.
    pub action: MavAction,
}

/// A MAV reached through its autopilot. Its safe state is holding position.
pub trait Mav: Device {
    /// The latest state, with its status.
    fn read_state(&mut self, now: Nanos) -> Reading<MavState>;

    /// Sends a setpoint (the autopilot must be in offboard mode to follow it).
    fn send_setpoint(&mut self, sp: &MavSetpoint, now: Nanos) -> Result<(), Self::Error>;

    /// Starts the switch to offboard (or guided) and arming; the state's mode and `armed` say
    /// when it is done.
    fn engage(&mut self, now: Nanos) -> Result<(), Self::Error>;

    /// Commands a landing where the MAV is; setpoints stop being followed.
    fn land(&mut self, now: Nanos) -> Result<(), Self::Error>;
}
