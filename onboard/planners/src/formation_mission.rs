//! A mission's `[formation]` section as the formation planner's problem: the world to plan in
//! and the planner's configuration.

use std::path::Path;

use formation::{Method, PlanConfig, Pose, Variant, World};
use settings::formation::{FormationMethod, FormationMission, FormationVariant};

use crate::error::PlannersError;

/// The formation planning problem of a mission: obstacles from `world.circles` or the
/// section's world file, start and goal from the mission.
pub fn mission_world(
    mission_path: &Path,
    mission: &settings::MissionConfig,
    f: &FormationMission,
) -> Result<World, PlannersError> {
    let obstacles = match &f.world_file {
        Some(file) => {
            let p = Path::new(file);
            let p = if p.is_absolute() {
                p.to_path_buf()
            } else {
                mission_path.parent().unwrap_or(Path::new(".")).join(p)
            };
            World::load(&p)
                .map_err(|e| {
                    PlannersError::mission(mission_path, "formation.world_file", e.to_string())
                })?
                .obstacles
        }
        None => mission
            .world
            .circles
            .iter()
            .map(|c| formation::Obstacle {
                x: c.x,
                y: c.y,
                r: c.r,
            })
            .collect(),
    };
    let goal = mission
        .goals
        .first()
        .ok_or_else(|| PlannersError::mission(mission_path, "goals", "the mission has no goal"))?;
    let world = World {
        obstacles,
        start: Pose::new(mission.start.x, mission.start.y, mission.start.yaw),
        goal: Pose::new(goal.x, goal.y, f.goal_yaw_rad),
        formation: f
            .offsets
            .iter()
            .map(|d| formation::Point::new(d[0], d[1]))
            .collect(),
        clearance: f.clearance_m,
    };
    world.validate().map_err(|e| {
        PlannersError::mission(
            mission_path,
            "formation",
            format!("the formation cannot plan here: {e}"),
        )
    })?;
    Ok(world)
}

/// The planner configuration of a `[formation]` section.
pub fn plan_config(f: &FormationMission) -> PlanConfig {
    let p = &f.planner;
    let mut cfg = PlanConfig {
        method: match p.method {
            FormationMethod::Cbp => Method::Cbp,
            FormationMethod::Li => Method::Li,
        },
        variant: match p.variant {
            FormationVariant::Rrt => Variant::Rrt,
            FormationVariant::Birrt => Variant::BiRrt,
            FormationVariant::Rrtstar => Variant::RrtStar,
        },
        seed: p.seed,
        max_nodes: p.max_nodes,
        keep_tree: false,
        ..PlanConfig::default()
    };
    cfg.cbp.limits.v_max = p.vs_max_speed_mps;
    cfg.cbp.limits.omega_max = p.vs_max_turn_radps;
    cfg
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mission(extra_world: &str, formation_extra: &str) -> settings::MissionConfig {
        let text = format!(
            r#"
name = "t"
robot = "r.toml"
seed = 1
duration_s = 10
kind = "formation_carry"
start = {{ x = -4.0, y = 0.0 }}
goals = [{{ x = 4.0, y = 0.0 }}]
[world]
bounds = {{ min_x = -10, min_y = -10, max_x = 10, max_y = 10 }}
{extra_world}
[formation]
offsets = [[0.0, 0.0], [1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]
robot_radius_m = 0.3
clearance_m = 0.5
limits = {{ max_velocity_mps = 0.6, max_acceleration_mps2 = 0.5, max_jerk_mps3 = 1.5 }}
{formation_extra}
"#
        );
        settings::parse_toml(Path::new("m.toml"), &text).expect("mission parses")
    }

    #[test]
    fn obstacles_come_from_the_world_file_or_the_mission() {
        let here = Path::new(env!("CARGO_MANIFEST_DIR")).join("m.toml");
        let m = mission(
            "",
            "world_file = \"../formation/worlds/single_obstacle.json\"",
        );
        assert_eq!(m.validate(), Ok(()));
        let f = m.formation.as_ref().expect("formation");
        let w = mission_world(&here, &m, f).expect("world file");
        assert_eq!(w.obstacles.len(), 1);
        assert!((w.obstacles[0].y - 0.1).abs() < 1e-12);
        assert_eq!(w.formation.len(), 5);

        let m = mission("circles = [{ x = 0.0, y = 3.0, r = 0.5 }]", "");
        let f = m.formation.as_ref().expect("formation");
        let w = mission_world(&here, &m, f).expect("inline");
        assert_eq!((w.obstacles.len(), w.obstacles[0].y), (1, 3.0));

        // Both at once: one truth only.
        let m = mission(
            "circles = [{ x = 0.0, y = 3.0, r = 0.5 }]",
            "world_file = \"w.json\"",
        );
        assert_eq!(m.validate().expect_err("both").0, "formation.world_file");
        // A missing world file names itself.
        let m = mission("", "world_file = \"missing.json\"");
        let f = m.formation.as_ref().expect("formation");
        let e = mission_world(&here, &m, f)
            .expect_err("missing")
            .to_string();
        assert!(
            e.contains("formation.world_file") && e.contains("missing.json"),
            "{e}"
        );
    }
}
