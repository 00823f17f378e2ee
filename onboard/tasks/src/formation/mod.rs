//! Formation carrying (annex A): M point robots carry an object along a timed CBP-RRT plan, each
//! tracking its slot p_vs(t) + R(θ_vs(t)) d_i of the planned virtual structure (the graph of
//! `config/robots/formation_team.toml`).
//!
//! - [`trajectory`] and [`feed`]: the trajectory thread beside the loop receives the plan over
//!   iceoryx2, makes jerk-limited setpoints with Ruckig and streams one frame per period to the
//!   `setpoint_feed` endpoint (why not in the cycle: see [`trajectory`]).
//! - The tasks, in order: `formation_setpoints` (this period's frame, held between frames),
//!   `formation_guard` (stale measurements, a starved feed or a bad frame brake every robot),
//!   one `slot_tracker` per robot (feed-forward plus PD), `formation_goal` (every robot at rest
//!   on its final slot).
//! - [`member`]: `formation_member_state`, what one robot of a distributed team (each robot's
//!   controller in its own process or computer) tells the team's coordinator.

pub mod feed;
pub mod goal;
pub mod guard;
pub mod member;
pub mod setpoints;
pub mod tracker;
pub mod trajectory;

use serde::{Deserialize, Serialize};

pub use feed::{FeedConfig, FeedState, SetpointFeed};
pub use trajectory::{SetpointLimits, TimedPath, slot};

/// The most robots of one formation (the formation plan request's capacity).
pub const MAX_ROBOTS: usize = ipc::MAX_FORMATION_ROBOTS;

/// One robot's setpoint: where its slot trajectory is, how fast, how it accelerates.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Setpoint {
    /// Position, m.
    pub p: [f64; 2],
    /// Velocity, m/s.
    pub v: [f64; 2],
    /// Acceleration, m/s².
    pub a: [f64; 2],
}

/// The setpoints of every robot for one control period (`trajectory.frame`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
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

/// The setpoints every tracker follows this cycle (`setpoints.held`): the newest frame's, held
/// between frames, or before the motion each robot's first measured position.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct HeldSetpoints {
    /// Per robot.
    pub setpoints: [Setpoint; MAX_ROBOTS],
    /// Index of the frame held (0 before the motion).
    pub frame_index: u64,
    /// Plan time of the setpoints, s.
    pub path_time_s: f64,
    /// Lag of the setpoints behind the plan's schedule, s.
    pub schedule_lag_s: f64,
    /// The last frame has been reached.
    pub motion_done: bool,
    /// This cycle's frame held non-finite numbers and was ignored.
    pub bad_frame: bool,
}

/// `v` scaled down to norm `max` when longer; non-finite gives zero.
pub(crate) fn clamp_norm(v: [f64; 2], max: f64) -> [f64; 2] {
    let n = v[0].hypot(v[1]);
    if !n.is_finite() {
        [0.0, 0.0]
    } else if n > max && n > 0.0 {
        [v[0] * max / n, v[1] * max / n]
    } else {
        v
    }
}

/// The `states` list input of the robots of the team (at most [`MAX_ROBOTS`]).
pub(crate) fn robot_states(
    p: &mut runtime::PortBinder<'_>,
) -> Result<runtime::InputList<hal::Reading<hal::point::PointState>>, runtime::GraphError> {
    let states = p.input_list("states")?;
    if states.len() > MAX_ROBOTS {
        return Err(runtime::GraphError {
            key: format!("{}.inputs.states", p.key()),
            reason: format!("at most {MAX_ROBOTS} robots"),
        });
    }
    Ok(states)
}

/// The formation section of the run's mission, or the issue naming what is missing.
pub(crate) fn mission_formation<'a>(
    ctx: &'a runtime::BuildContext<'_>,
) -> Result<&'a settings::formation::FormationMission, runtime::ConfigIssue> {
    ctx.mission
        .and_then(|m| m.formation.as_ref())
        .ok_or_else(|| {
            runtime::ConfigIssue::new(
                "",
                "formation tasks need a mission with a [formation] section",
            )
        })
}

#[cfg(test)]
mod tests;
