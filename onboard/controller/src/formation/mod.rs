//! The formation task set: M point robots carry an object along a CBP-RRT plan (annex A), each
//! tracking its slot p_vs(t) + R(θ_vs(t)) d_i of the planned virtual structure.
//!
//! - [`trajectory`]: the trajectory thread. It receives the timed plan, makes jerk-limited
//!   setpoints with Ruckig and streams them to the loop (why not in the cycle: see there).
//! - [`tasks`]: the cycle's tasks, in order: `setpoints` (take this period's frame), one
//!   `slot_i` tracker per robot (feed-forward acceleration plus PD on position and velocity), and
//!   `safety` (stale measurements or a starved feed brake every robot; goal detection).
//! - [`FormationLoop`]: read every robot, run the tasks, command every robot, measure itself.
//!
//! The robots are reached through the `hal` device trait [`PointFleet`]: measured position and
//! velocity in, an acceleration command out. The simulated fleet (`sim_hal::points`) is its only
//! implementation so far, glued in by the `onboard` command.

pub mod run_loop;
pub mod tasks;
pub mod trajectory;

pub use run_loop::FormationLoop;
pub use tasks::{FormationInputs, FormationOutputs, FormationTaskConfig, FormationTasks};
pub use trajectory::{FeedConfig, FeedState, SetpointFeed, SetpointLimits, TimedPath};

pub use hal::fleet::{PointFleet, PointState};

/// The most robots of one formation: the task list holds [`crate::runtime::stats::MAX_TASKS`]
/// tasks, two of which are `setpoints` and `safety`.
pub const MAX_ROBOTS: usize = 6;

/// Names of the tasks for `m` robots, in task-list order (outside the cycle).
pub fn task_names(m: usize) -> Vec<&'static str> {
    const SLOTS: [&str; MAX_ROBOTS] = ["slot_0", "slot_1", "slot_2", "slot_3", "slot_4", "slot_5"];
    let mut v = vec!["setpoints"];
    v.extend(SLOTS.iter().take(m.min(MAX_ROBOTS)));
    v.push("safety");
    v
}

/// One robot's setpoint: where its slot trajectory is, how fast, how it accelerates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Setpoint {
    /// Position, m.
    pub p: [f64; 2],
    /// Velocity, m/s.
    pub v: [f64; 2],
    /// Acceleration, m/s².
    pub a: [f64; 2],
}

/// The setpoints of every robot for one control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SetpointFrame {
    /// Period number from the start of the motion (frame k applies k periods after it).
    pub index: u64,
    /// Plan time the setpoints stand at, s.
    pub path_time_s: f64,
    /// How far the setpoints are behind the plan's schedule, s (0 when every segment was
    /// feasible in its 0.2 s).
    pub schedule_lag_s: f64,
    /// The final, resting setpoints.
    pub last: bool,
    /// Per robot.
    pub setpoints: [Setpoint; MAX_ROBOTS],
}

#[cfg(test)]
mod tests;
