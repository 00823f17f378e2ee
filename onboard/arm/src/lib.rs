//! The six-joint arm of the UGV (Jaco2-like, §1.3.2): written once for the real arm and the
//! simulated one, `no_std` and allocation-free so every part runs inside the control loop.
//!
//! - [`kinematics`]: the DH chain from the robot file, forward kinematics and the geometric
//!   Jacobian.
//! - [`ik`]: one damped-least-squares differential IK step, with joint position and velocity
//!   limits.
//! - [`hybrid`]: hybrid force/position control near a target (annex D §V-A, annex E §III-D):
//!   a set normal force along the approach vector, position control orthogonal to it, with the
//!   surface stiffness estimated online ([`stiffness`]).
//! - [`driver`]: six CiA 402 joints in cyclic synchronous position mode on one CAN bus, through
//!   `canopen::drive::Cia402Drive`, as a `hal::arm::Arm`.
#![no_std]
#![warn(missing_docs)]

pub mod driver;
pub mod hybrid;
pub mod ik;
pub mod kinematics;
pub mod stiffness;

/// Joints of the arm.
pub const JOINTS: usize = 6;

pub use kinematics::{Chain, Dh};
