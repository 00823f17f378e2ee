//! Real `hal` backends for the robot computer.
//!
//! The clock is the Linux monotonic clock with absolute-deadline sleeping; the CAN bus is
//! SocketCAN behind the `embedded-can` traits, so the arm and force-sensor protocols written
//! against `hal::can` run on it unchanged. The WiFi adapters are read from the Linux wireless
//! stack (nl80211, or `/proc/net/wireless`) by a reader thread ([`wifi`]). The EPM gripper's
//! pulse-driver board is reached over its serial protocol ([`epm`]). The tracked drive base is two
//! CiA 402 drives over CANopen on any of those buses ([`tracks`]). The MAV is its autopilot
//! (PX4, ArduPilot) over MAVLink 2 ([`mav`]); its down camera is a V4L2 device read by a capture
//! thread ([`camera`]). Each device of a
//! robot file names its driver; the [`registry`] says which exist, so `onboard run` can refuse
//! clearly when one is missing.

pub mod camera;
pub mod can;
pub mod clock;
pub mod epm;
pub mod mav;
pub mod registry;
pub mod tracks;
pub mod wifi;

pub use clock::MonotonicClock;
