//! Radio map and communication-aware motion planning for the planner process (annex B, §1.3.3).
//!
//! - [`wmg`]: the Wireless Map Generator, a Gaussian random field over (x, y) with one layer per
//!   access point, online sample management and maximum-likelihood hyperparameters.
//! - [`terrain`]: a 2.5-D traversability grid standing in for annex B eq. 10.
//! - [`rcamp`]: the randomized A* with the cost of eqs. 11-12, the hierarchical RSS_min variant,
//!   global and local planners with replanning, and self-repair on link loss.
//! - [`tool`]: the offline `onboard wmg` map tool and the RSS log CSV format.
//! - [`radio_model`] and [`scenario`]: the eq. 1 radio model and synthetic worlds used by tests,
//!   benchmarks and simulations (never by onboard code as ground truth).
//!
//! This crate runs outside the control loop and may allocate. It draws nothing: the `pictures`
//! crate turns its radio maps and paths into pictures.
#![warn(missing_docs)]

pub mod geom;
pub mod kdtree;
pub mod radio_model;
pub mod rcamp;
pub mod scenario;
pub mod terrain;
pub mod tool;
pub mod wmg;

pub use geom::{GridSpec, Point};
