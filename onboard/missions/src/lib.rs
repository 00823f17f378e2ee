//! Missions as a library: the drivers (lock-step, paced real time, hardware in the loop) written
//! once around the one control loop, the simulator as a backend, the mission kinds (build the
//! graph and the world, score the run), their reports and pictures, and the records.
//!
//! - [`driver`]: how time passes; what a mission kind sees before and after each cycle.
//! - [`sim`]: the devices of a graph made of `sim_hal`'s world.
//! - [`kinds`]: `ugv_navigation`, `rcamp`, `doa_evaluation`, `formation_carry`.
//! - [`children`]: the planner and world processes of a run.
//! - [`recording`], [`report`], [`paths`], [`signals`], [`error`].
#![warn(missing_docs)]

pub mod can_report;
pub mod can_world;
pub mod children;
pub mod driver;
pub mod error;
pub mod hil;
pub mod kinds;
pub mod lockstep_run;
pub mod paths;
pub mod real;
pub mod recording;
pub mod replay;
pub mod report;
pub mod run_sim;
pub mod signals;
pub mod sim;
pub mod timing;
pub mod tools;
pub mod tracks_endpoint;

pub use error::MissionError;
