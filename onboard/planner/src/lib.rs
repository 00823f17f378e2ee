//! The planner process (non-real-time, allocates freely).
//!
//! It builds an occupancy grid from the mission's obstacles inflated by the robot's radius
//! ([`grid`]), answers plan requests with A* ([`astar`]), and replans when the map changes
//! ([`service`]). Later planners (RCAMP, CBP-RRT) plug in beside it behind the same services.
#![warn(missing_docs)]

pub mod astar;
pub mod grid;
pub mod service;

pub use astar::{PlanOutcome, plan_path};
pub use grid::OccupancyGrid;
