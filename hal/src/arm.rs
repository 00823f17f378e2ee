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
}
