//! The localization back-end (annex G §III-E): RANSAC rejection of matches, then Gauss-Newton over
//! matching, observation and odometry constraints.
//!
//! Annex G initialises the robot at the mean of the matched database vertices; we start
//! Gauss-Newton from the RANSAC consensus instead, which also gives the yaw the mean cannot.

pub mod gauss_newton;
pub mod pose;
pub mod ransac;

pub use gauss_newton::{Solution, optimise};
pub use pose::Pose4;
pub use ransac::{Consensus, align, ransac};
