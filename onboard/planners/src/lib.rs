//! The planner processes (non-real-time, allocate freely), one module per service.
//!
//! Every service opens its endpoints and implements [`serve::Service`]; one skeleton
//! ([`serve::serve`]) polls it until the process is asked to stop, and [`mains`] holds each
//! process's `main`.
//!
//! - [`astar_service`]: an occupancy grid from the mission's obstacles inflated by the robot's
//!   radius ([`grid`]), plan requests answered with A* ([`astar`]), replans when the map changes.
//! - [`radio_service`]: WMG + RCAMP (annex B); the same plan protocol, learning the radio map
//!   from the controller's WiFi samples; [`radio_dump`] writes what it learned.
//! - [`formation_service`]: CBP-RRT (annex A) on the problem of a mission's `[formation]`
//!   section ([`formation_mission`]), timed and smoothed.
//! - [`xview_service`]: X-View (annex G): a database graph in, query graphs answered with the
//!   query robot's pose in the database frame and a consistency score.
//! - [`explore_service`]: active tactile exploration (annex D): a surface cloud in, touch
//!   targets out, each touch's measurements learned, regions classified.
//! - [`deform_service`]: deformability (annex E): the surface in, each push's dent turned into
//!   a β by shape matching, the β-field learned, the next push where it is uncertain.
//! - [`endpoints`]: liveness and plan-protocol endpoints the services share.
#![warn(missing_docs)]

pub mod astar;
pub mod astar_service;
pub mod deform_service;
pub mod endpoints;
pub mod error;
pub mod explore_service;
pub mod formation_mission;
pub mod formation_service;
pub mod grid;
pub mod mains;
pub mod radio_dump;
pub mod radio_service;
pub mod serve;
pub mod tactile_plan;
pub mod xview_service;

pub use astar::{PlanOutcome, plan_path};
pub use error::PlannersError;
pub use grid::OccupancyGrid;
pub use mains::ProcessArgs;
pub use serve::{Service, serve};
