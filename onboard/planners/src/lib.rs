//! The planner processes (non-real-time, allocate freely), one module per service.
//!
//! It builds an occupancy grid from the mission's obstacles inflated by the robot's radius
//! ([`grid`]), answers plan requests with A* ([`astar`]), and replans when the map changes
//! ([`service`]). The radio planner ([`radio_service`]: WMG + RCAMP) serves the same plan protocol
//! and learns the radio map from the controller's WiFi samples.
#![warn(missing_docs)]

pub mod astar;
pub mod endpoints;
pub mod grid;
pub mod radio_service;
pub mod service;

pub use astar::{PlanOutcome, plan_path};
pub use grid::OccupancyGrid;
