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

use hal::base::VelocityCommand;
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

/// The base's speed and acceleration limits: the robot file's `[limits]`, which the follower and
/// the teleop task keep their commands within (not a task key: a robot has one set of limits).
pub use settings::robot::Limits as BaseLimits;

/// `desired`, moved from `last` by no more than `limits`' accelerations allow in `dt` s.
pub fn ramp(
    limits: &BaseLimits,
    last: VelocityCommand,
    desired: VelocityCommand,
    dt: f64,
) -> VelocityCommand {
    let step = |from: f64, to: f64, max: f64| from + (to - from).clamp(-max, max);
    VelocityCommand {
        linear_mps: step(
            last.linear_mps,
            desired.linear_mps,
            limits.max_linear_accel_mps2 * dt,
        ),
        angular_radps: step(
            last.angular_radps,
            desired.angular_radps,
            limits.max_angular_accel_radps2 * dt,
        ),
    }
}

/// A task's configuration: its section of the robot file and the robot's limits. The whole is
/// recorded (replay rebuilds the task with the limits it ran with); only `S` is read from the
/// section, so a section that names a limit is refused as an unknown key rather than silently
/// overwritten.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WithLimits<S> {
    /// The task's own section.
    pub section: S,
    /// The robot's limits.
    pub limits: BaseLimits,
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
    /// A teleoperated robot's operator commands are stale (the operator stands in for the
    /// planner).
    pub operator_lost: bool,
}

#[cfg(test)]
mod tests;
