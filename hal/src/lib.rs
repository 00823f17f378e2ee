//! Hardware abstraction layer of the onboard stack: the only door to the world and to time.
//!
//! Every device role of the robots has one small trait here and plain, fixed-size message types,
//! so that the real drivers (`onboard/drivers`) and the simulated world (`sim_hal`) are
//! interchangeable and the control loop never allocates. Reads return a [`Reading`] that carries a
//! [`Status`] (fresh, stale, failed); errors map to one generic [`ErrorKind`] that generic code can
//! act on without knowing the backend (after `embedded-hal`).
//!
//! Units are SI; frames follow ROS REP-103/105 (x forward, y left, z up; world ENU). Timestamps are
//! monotonic nanoseconds from the [`clock::Clock`].
#![no_std]
#![warn(missing_docs)]

pub mod angle;
pub mod antenna;
pub mod arm;
pub mod base;
pub mod camera;
pub mod can;
pub mod clock;
pub mod device;
pub mod epm;
pub mod error;
pub mod force;
pub mod force_frame;
pub mod mav;
pub mod point;
pub mod reading;
pub mod team;
pub mod wifi;

pub use clock::{Clock, Nanos};
pub use device::Device;
pub use error::{Error, ErrorKind};
pub use reading::{Reading, Status};
