//! `formation_carry_distributed`: the formation of `formation_carry` with each robot's
//! controller in its own process, as on one computer per robot (issue 15).
//!
//! - [`member`]: one robot (`onboard formation-member`, hidden): a one-robot formation graph in
//!   its own iceoryx2 namespace, paced in real time on the team's mission clock, with its own
//!   simulated world; it writes its ground truth when stopped.
//! - [`coordinator`]: the process started with the mission (`onboard sim`): the formation
//!   planner, every robot and its bridge (`onboard bridge`, one per robot), the plan over Zenoh
//!   with a common start time, the figures from the robots' states over Zenoh and their reports.

pub mod coordinator;
pub mod member;

use settings::formation::{DistributedTeam, FormationMission};
use settings::world::{Circle, Obstacle};

use super::ugv::MissionFiles;
use crate::error::MissionError;

/// The one plan request of a run (the coordinator's; every member's feed takes its answer).
pub const REQUEST_SEQ: u64 = 1;

/// The mission's formation and its team; a usage error when it has none.
pub fn team(files: &MissionFiles) -> Result<(&FormationMission, &DistributedTeam), MissionError> {
    let missing = |what: &str| {
        MissionError::Usage(format!(
            "{}: a formation_carry_distributed mission needs {what}",
            files.mission_path.display()
        ))
    };
    let f = files
        .mission
        .formation
        .as_ref()
        .ok_or_else(|| missing("a [formation] section"))?;
    let t = f
        .distributed
        .as_ref()
        .ok_or_else(|| missing("a [formation.distributed] section"))?;
    Ok((f, t))
}

/// The planning problem's obstacles (checked as the planner checks them, so that a bad start or
/// goal is a clear error).
pub fn mission_circles(
    files: &MissionFiles,
    f: &FormationMission,
) -> Result<Vec<Circle>, MissionError> {
    let w = planners::formation_mission::mission_world(&files.mission_path, &files.mission, f)?;
    Ok(w.obstacles
        .iter()
        .map(|o| Circle {
            x: o.x,
            y: o.y,
            r: o.r,
        })
        .collect())
}

/// The same as the simulator's obstacles.
pub fn mission_obstacles(
    files: &MissionFiles,
    f: &FormationMission,
) -> Result<Vec<Obstacle>, MissionError> {
    Ok(mission_circles(files, f)?
        .into_iter()
        .map(Obstacle::Circle)
        .collect())
}
