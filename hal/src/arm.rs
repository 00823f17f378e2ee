//! The manipulator arm: joint state in, joint commands out.

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::device::Device;
use crate::reading::Reading;

/// The most joints an arm has.
pub const MAX_JOINTS: usize = 7;

/// Positions, velocities and efforts of the arm's joints.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    /// How many joints are in use.
    pub count: u8,
    /// Joint positions, rad (or m for prismatic joints).
    pub position: [f64; MAX_JOINTS],
    /// Joint velocities, rad/s.
    pub velocity: [f64; MAX_JOINTS],
    /// Joint efforts, N m.
    pub effort: [f64; MAX_JOINTS],
}

/// Which quantity a joint command sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum JointCommandMode {
    /// Target positions.
    #[default]
    Position,
    /// Target velocities.
    Velocity,
    /// Target efforts.
    Effort,
}

/// A command for all joints at once.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct JointCommand {
    /// What `values` means.
    pub mode: JointCommandMode,
    /// One value per joint, in the unit of `mode`.
    pub values: [f64; MAX_JOINTS],
}

/// An arm. Its safe state is holding the current position.
pub trait Arm: Device {
    /// The latest joint state, with its status.
    fn read_joints(&mut self, now: Nanos) -> Reading<JointState>;

    /// Sends a joint command.
    fn command(&mut self, cmd: &JointCommand, now: Nanos) -> Result<(), Self::Error>;

    /// What the driver knows of its joints (the default: nothing).
    fn health(&self) -> ArmHealth {
        ArmHealth::default()
    }
}

/// The joints' health as the arm's driver sees it: bit k of a mask is joint k.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ArmHealth {
    /// Joints that follow their targets (operation enabled).
    pub enabled: u8,
    /// Joints in a fault (of the drive's own or of the link).
    pub faulted: u8,
    /// Joints that fell silent (heartbeat or TPDOs lost).
    pub heartbeat_lost: u8,
    /// Every joint is enabled.
    pub all_enabled: bool,
    /// Faults declared so far, all joints.
    pub faults: u32,
    /// Silences (heartbeat or TPDO losses) so far, all joints.
    pub heartbeat_losses: u32,
    /// Bring-ups (NMT reset and configuration) so far, all joints; one each at start.
    pub bring_ups: u32,
    /// Fault resets the driver tried.
    pub recoveries: u32,
    /// Errors the bus reported (destroyed frames, overruns) so far.
    pub bus_errors: u64,
    /// Bus errors within the last window of the driver.
    pub recent_bus_errors: u32,
}
