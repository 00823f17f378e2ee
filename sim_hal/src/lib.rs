//! The simulated world of the onboard stack and its `hal` implementations.
//!
//! A seeded, deterministic world is stepped by the controller's clock: in lock-step
//! ([`lockstep`]) the clock's `sleep_until` advances the world to the deadline at once, so a run is
//! exact and as fast as the CPU allows; in real time ([`hil`]) the world runs in its own process
//! and the controller reaches it over iceoryx2 through the same `hal` traits. Ground truth
//! ([`Truth`]) is for mission metrics only; onboard code never reads it.

pub mod arm;
pub mod can;
pub mod down_camera;
pub mod epm;
pub mod fpv_camera;
pub mod geometry;
pub mod hil;
pub mod lockstep;
pub mod mav;
mod noise;
pub mod paced;
pub mod points;
pub mod semantic;
pub mod site;
pub mod tabletop;
pub mod tracks;
pub mod ugv;

pub use lockstep::{LockstepClock, LockstepWifi, LockstepWorld, SimBase};
pub use ugv::{Truth, UgvWorld};
