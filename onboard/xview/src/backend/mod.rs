//! The localization back-end (annex G §III-E): RANSAC rejection of matches, then Gauss-Newton over
//! matching, observation and odometry constraints.

pub mod gauss_newton;
pub mod pose;
pub mod ransac;

pub use gauss_newton::{Solution, optimise};
pub use pose::Pose4;
pub use ransac::{Consensus, align, ransac};
