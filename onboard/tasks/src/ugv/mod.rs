//! UGV navigation: state estimation, the plan client, path following, safety and the robot
//! state, in that order (the graph of `config/robots/ugv.toml`).
//!
//! The slots between them are the plain types of this module: the estimate, the plan to follow
//! and the plan client's status.

pub mod estimator;
pub mod follower;
pub mod plan_client;
pub mod safety;
pub mod state;
pub mod teleop;

use ipc::Plan;
use serde::{Deserialize, Serialize};

pub use estimator::StateEstimator;
pub use follower::PathFollower;
pub use plan_client::PlanClient;
pub use safety::UgvSafety;
pub use state::RobotStateReport;
pub use teleop::Teleop;

/// The estimated state of the base (`state_estimator.estimate`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EstimatedState {
    /// x, m.
    pub x_m: f64,
    /// y, m.
    pub y_m: f64,
    /// Heading, rad.
    pub yaw_rad: f64,
    /// Forward speed, m/s.
    pub linear_mps: f64,
    /// Yaw rate, rad/s.
    pub angular_radps: f64,
    /// A fresh, finite odometry reading has been seen within the odometry timeout.
    pub valid: bool,
}

/// A goal of the plan client.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct GoalSpec {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Reached within, m.
    pub tolerance_m: f64,
}

/// The plan to follow (`plan_client.plan`): kept in its slot between cycles and changed only
/// when the plan client accepts or drops a plan, so a cycle copies no waypoints.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ActivePlan {
    /// There is a plan for the current goal and the mission is not complete.
    pub valid: bool,
    /// The plan (meaningless when not valid).
    pub plan: Plan,
}

impl ActivePlan {
    /// The plan, when there is a valid one.
    pub fn get(&self) -> Option<&Plan> {
        self.valid.then_some(&self.plan)
    }
}

/// What the plan client knows (`plan_client.status`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PlanStatus {
    /// The goal being driven to (the last one once complete).
    pub goal: GoalSpec,
    /// Its index.
    pub goal_index: u32,
    /// Every goal reached.
    pub complete: bool,
    /// The planner answered within its timeout.
    pub planner_alive: bool,
    /// The planner said there is no path to the current goal.
    pub no_path: bool,
}

#[cfg(test)]
mod tests;
