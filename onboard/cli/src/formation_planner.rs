//! `onboard formation-planner MISSION --ns NS` (hidden; started by `onboard sim` for a
//! `formation_carry` mission): serves formation plan requests over iceoryx2 with CBP-RRT
//! (annex A) on the mission's obstacles, shortcut, rounded, timed and smoothed
//! ([`formation::smoothing`], [`formation::timing`]), and answers liveness pings.

use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use formation::smoothing::{SHORTCUT_MARGIN_M, SMOOTH_WINDOW_S, round_corners, shortcut, smooth};
use formation::timing::{TIMED_STEP_S, max_slot_speed, time_path};
use formation::{Method, PlanConfig, Pose, Variant, World};
use ipc::node::{publisher, subscriber};
use ipc::{
    FormationPlan, FormationPlanRequest, FormationState, MAX_FORMATION_STATES, Ping, Pong,
    formation_status, services,
};
use settings::formation::{FormationMethod, FormationMission, FormationVariant};

use crate::error::CliError;
use crate::{paths, signals};

/// Idle poll period.
const IDLE_SLEEP: Duration = Duration::from_micros(100);

/// The formation planning problem of a mission: obstacles from `world.circles` or the
/// section's world file, start and goal from the mission.
pub fn mission_world(
    mission_path: &Path,
    mission: &settings::MissionConfig,
    f: &FormationMission,
) -> Result<World, CliError> {
    let obstacles = match &f.world_file {
        Some(file) => {
            let p = Path::new(file);
            let p = if p.is_absolute() {
                p.to_path_buf()
            } else {
                mission_path.parent().unwrap_or(Path::new(".")).join(p)
            };
            World::load(&p)
                .map_err(|e| CliError::Usage(format!("formation.world_file: {e}")))?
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
        .ok_or_else(|| CliError::Usage("the mission has no goal".into()))?;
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
        CliError::Usage(format!(
            "{}: key `formation`: the formation cannot plan here: {e}",
            mission_path.display()
        ))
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

/// Answers one request: CBP-RRT on `base`'s obstacles from the request's start to its goal,
/// timed.
pub fn answer(
    base: &World,
    cfg: &PlanConfig,
    req: &FormationPlanRequest,
    plan_seq: u64,
) -> Box<FormationPlan> {
    let started = Instant::now();
    let mut plan = Box::new(FormationPlan {
        request_seq: req.seq,
        plan_seq,
        dt_s: TIMED_STEP_S,
        ..FormationPlan::default()
    });
    let offsets = req.formation();
    let finite = [
        req.start.x,
        req.start.y,
        req.start.yaw,
        req.goal.x,
        req.goal.y,
        req.goal.yaw,
    ]
    .iter()
    .chain(offsets.iter().flatten())
    .all(|v| v.is_finite());
    if offsets.is_empty()
        || !finite
        || !(req.max_slot_speed_mps > 0.0 && req.max_slot_accel_mps2 > 0.0)
    {
        plan.status = formation_status::BAD_REQUEST;
        return plan;
    }
    let world = World {
        start: Pose::new(req.start.x, req.start.y, req.start.yaw),
        goal: Pose::new(req.goal.x, req.goal.y, req.goal.yaw),
        formation: offsets
            .iter()
            .map(|d| formation::Point::new(d[0], d[1]))
            .collect(),
        ..base.clone()
    };
    if let Err(e) = world.validate() {
        log::warn!("formation request {}: {e}", req.seq);
        plan.status = formation_status::BLOCKED;
        return plan;
    }
    // Plan, shortcut and round with a margin over the clearance: CBP and shortcuts hug the
    // obstacles they pass, and the smoothing below needs room to cut corners. The smoothed
    // motion is then checked against the clearance itself.
    let roomy = World {
        clearance: world.clearance + SHORTCUT_MARGIN_M,
        ..world.clone()
    };
    // (Without the margin when start or goal leave no room for it.)
    let roomy = if roomy.validate().is_ok() {
        roomy
    } else {
        world.clone()
    };
    let result = match formation::plan(&roomy, cfg) {
        Ok(r) => r,
        Err(e) => {
            log::warn!("formation request {}: {e}", req.seq);
            plan.status = formation_status::BAD_REQUEST;
            return plan;
        }
    };
    if !result.success {
        log::warn!(
            "formation request {}: no path in {} nodes",
            req.seq,
            result.nodes
        );
        plan.status = formation_status::NO_PATH;
        return plan;
    }
    let poses: Vec<Pose> = result.path.iter().map(|s| s.pose()).collect();
    let short = shortcut(&roomy, &poses);
    log::info!(
        "formation request {}: {} states, {} after shortcutting",
        req.seq,
        poses.len(),
        short.len()
    );
    for p in &short {
        log::debug!("  shortcut pose {:.2} {:.2} {:.3}", p.x, p.y, p.theta);
    }
    // Round the corners as much as the clearance allows (a sharp corner would make the slots
    // stop there).
    let rounded = [15, 9, 5]
        .iter()
        .find_map(|&k| round_corners(&roomy, &short, 0.1, k))
        .unwrap_or(short);
    // Time it, then smooth it in time so that the slots' acceleration and jerk stay bounded
    // (what lets Ruckig pass every 0.2 s state on time). Smoothing cuts corners a little; where
    // that would break the clearance, slower motion cuts them less.
    let mut chosen = None;
    'search: for window in [SMOOTH_WINDOW_S, 0.6, 0.4] {
        for factor in [1.0, 0.7, 0.5, 0.35] {
            let timed = time_path(
                &rounded,
                offsets,
                factor * req.max_slot_speed_mps,
                req.max_slot_accel_mps2,
                TIMED_STEP_S,
            );
            // Accepted when it keeps the clearance and, measured on the states actually sent,
            // the slot speed bound of the request.
            if let Some(s) = smooth(&world, &timed, window)
                .filter(|s| max_slot_speed(s, offsets) <= 1.02 * req.max_slot_speed_mps)
            {
                log::info!(
                    "formation request {}: timed at {factor} of the slot speed, smoothed over \
                     {window} s",
                    req.seq
                );
                chosen = Some(s);
                break 'search;
            }
        }
    }
    let Some(timed) = chosen else {
        // Unsmoothed, Ruckig would have to stretch segments and could leave the path near an
        // obstacle: refuse rather than send a motion the robots cannot follow on time.
        log::warn!(
            "formation request {}: no smoothed timing keeps the clearance and the speed bound",
            req.seq
        );
        plan.status = formation_status::NO_PATH;
        return plan;
    };
    if timed.len() > MAX_FORMATION_STATES {
        plan.status = formation_status::TOO_LONG;
        return plan;
    }
    for (slot, s) in plan.states.iter_mut().zip(&timed) {
        *slot = FormationState {
            t_s: s.t_s,
            x: s.pose.x,
            y: s.pose.y,
            theta: s.pose.theta,
        };
    }
    plan.len = timed.len() as u32;
    plan.status = formation_status::OK;
    plan.planning_time_s = started.elapsed().as_secs_f64();
    log::info!(
        "formation request {} -> plan {}: {} nodes, path {:.1} m, {} states over {:.1} s, \
         planned in {:.2} s",
        req.seq,
        plan_seq,
        result.nodes,
        result.path_length_m,
        plan.len,
        plan.duration_s(),
        plan.planning_time_s
    );
    plan
}

/// `onboard formation-planner`: serves until SIGTERM.
pub fn main(mission_path: &Path, ns: &str) -> Result<ExitCode, CliError> {
    signals::install();
    let (mission, robot) = settings::load_mission(mission_path)?;
    let f = mission.formation.as_ref().ok_or_else(|| {
        CliError::Usage(format!(
            "{}: key `formation`: missing (the formation planner needs it)",
            mission_path.display()
        ))
    })?;
    let base = mission_world(mission_path, &mission, f)?;
    let cfg = plan_config(f);
    let iox = paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(
        &format!("formation-planner-{}", std::process::id()),
        iox.as_deref(),
    )?;
    let rb = robot.name.as_str();
    let requests =
        subscriber::<FormationPlanRequest>(&node, ns, rb, services::FORMATION_PLAN_REQUEST, 4)?;
    let pings = subscriber::<Ping>(&node, ns, rb, services::FORMATION_PING, 8)?;
    let plans = publisher::<FormationPlan>(&node, ns, rb, services::FORMATION_PLAN, 2)?;
    let pongs = publisher::<Pong>(&node, ns, rb, services::FORMATION_PONG, 8)?;
    let stop = signals::stop_flag();
    let mut plan_seq = 0;
    while !stop.load(Ordering::Relaxed) {
        let mut idle = true;
        while let Ok(Some(p)) = pings.receive() {
            idle = false;
            let _ = pongs.send_copy(Pong {
                seq: p.seq,
                stamp_ns: p.stamp_ns,
                map_epoch: 0,
            });
        }
        while let Ok(Some(r)) = requests.receive() {
            idle = false;
            let req = *r;
            plan_seq += 1;
            let plan = answer(&base, &cfg, &req, plan_seq);
            // Loan and write in place: the plan is 64 KiB, too big to copy through the stack
            // twice for nothing.
            match plans.loan_uninit() {
                Ok(sample) => {
                    let sample = sample.write_payload(*plan);
                    if sample.send().is_err() {
                        log::warn!("formation plan {plan_seq} not delivered");
                    }
                }
                Err(e) => log::warn!("formation plan {plan_seq}: cannot loan a sample: {e:?}"),
            }
        }
        if idle {
            std::thread::sleep(IDLE_SLEEP);
        }
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn offsets() -> Vec<[f64; 2]> {
        vec![[0.0, 0.0], [1.0, 1.0], [-1.0, -1.0]]
    }

    fn slot(s: &FormationState, d: [f64; 2]) -> [f64; 2] {
        let (sn, c) = s.theta.sin_cos();
        [s.x + c * d[0] - sn * d[1], s.y + sn * d[0] + c * d[1]]
    }

    #[test]
    fn answers_plan_time_and_refuse() {
        let base = World {
            obstacles: vec![formation::Obstacle {
                x: 4.0,
                y: 0.2,
                r: 0.5,
            }],
            start: Pose::new(0.0, 0.0, 0.0),
            goal: Pose::new(8.0, 0.0, 0.0),
            formation: vec![],
            clearance: 0.5,
        };
        let mut req = FormationPlanRequest {
            seq: 3,
            start: ipc::Pose2 {
                x: 0.0,
                y: 0.0,
                yaw: 0.0,
            },
            goal: ipc::Pose2 {
                x: 8.0,
                y: 0.0,
                yaw: 0.0,
            },
            max_slot_speed_mps: 0.5,
            max_slot_accel_mps2: 0.2,
            robots: 3,
            ..FormationPlanRequest::default()
        };
        for (i, d) in offsets().iter().enumerate() {
            req.offsets[i] = *d;
        }
        let cfg = PlanConfig {
            max_nodes: 5_000,
            keep_tree: false,
            ..PlanConfig::default()
        };
        let p = answer(&base, &cfg, &req, 1);
        assert_eq!(p.status, formation_status::OK);
        assert_eq!(p.request_seq, 3);
        let path = p.path();
        assert!(path.len() > 40);
        let end = path[path.len() - 1];
        assert!((end.x - 8.0).abs() < 0.02 && end.y.abs() < 0.02);
        // Every slot keeps the clearance from the obstacle along the timed path.
        for s in path {
            for d in offsets() {
                let q = slot(s, d);
                assert!((q[0] - 4.0).hypot(q[1] - 0.2) >= 0.5 + 0.5 - 1e-6);
            }
        }
        req.goal.x = 4.0;
        req.goal.y = 0.2;
        assert_eq!(
            answer(&base, &cfg, &req, 2).status,
            formation_status::BLOCKED
        );
        req.robots = 0;
        assert_eq!(
            answer(&base, &cfg, &req, 3).status,
            formation_status::BAD_REQUEST
        );
    }

    fn mission(extra_world: &str, formation_extra: &str) -> settings::MissionConfig {
        let text = format!(
            r#"
name = "t"
robot = "r.toml"
seed = 1
duration_s = 10
tasks = ["formation_carry"]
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
