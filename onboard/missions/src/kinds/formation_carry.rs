//! `onboard sim MISSION` for a `formation_carry` mission: M simulated point robots carry an
//! object in formation along a CBP-RRT plan (annex A), in lock-step.
//!
//! Start-up: the formation planner process starts and answers a ping; the controller's
//! trajectory thread subscribes to plans; the runner publishes one plan request. The world stays
//! frozen until the trajectory thread has the first setpoints (planning takes wall time, not
//! mission time), and before every later cycle until that period's setpoints are queued, so a
//! run is deterministic for its seed. Then every cycle reads the robots, tracks the slots and
//! commands accelerations; between cycles the runner takes the ground truth for the figures.
//!
//! The figures (ground truth, never seen by the controller):
//! - formation error of robot i at mission time t: e_i(t) = ‖p_i(t) − (p_vs(τ) + R(θ_vs(τ)) d_i)‖
//!   with τ = t − t_0 the time since the motion started (the cycle that tracked the first
//!   setpoint frame), p_vs and θ_vs linearly interpolated between the plan's 0.2 s states, and
//!   p_i the true position. Sampled every control period from t_0 until the mission ends, over
//!   every robot: `formation_error_max_m` is the largest, `formation_error_rms_m` the root mean
//!   square of all samples.
//! - clearance: the smallest distance from any robot's disc (radius `formation.robot_radius_m`)
//!   to any obstacle surface, every 1 ms of simulated time.
//! - collisions: robot-obstacle contacts plus robot-robot disc overlaps, each counted when it
//!   begins.
//! - time to goal: mission time when every robot has come to rest within
//!   `formation.goal_tolerance_m` of its final slot.

use std::time::{Duration, Instant};

use hal::clock::{nanos_to_secs, secs_to_nanos};
use ipc::{FormationPlanRequest, Pose2, SafeReasons};
use pictures::carry_picture;
use runtime::assemble::build_graph;
use runtime::stats::StatsSummary;
use runtime::{BuildContext, ControlLoop, SlotRef};
use serde::Serialize;
use settings::world::{Circle, Obstacle};
use sim_hal::points::{PointsClock, PointsLockstep, PointsSpec, PointsTruth, PointsWorld};
use tasks::formation::{
    FeedConfig, FeedState, HeldSetpoints, SetpointFeed, SetpointLimits, TimedPath, slot,
};

use super::ugv::{MissionFiles, need_slot};
use crate::children::start_planner;
use crate::driver::{Flow, Hooks, Loop, Pacing, Waiter, drive};
use crate::error::MissionError;
use crate::report::SafeStateLog;
use crate::run_sim::{PictureTarget, SimOptions};
use crate::sim::{SETPOINT_FEED, TeamDevices};

/// Wall time the planner gets for the plan (CBP-RRT on a cluttered world takes seconds).
const PLAN_WAIT: Duration = Duration::from_secs(120);

/// Slots accelerate, brake and turn at this fraction of the setpoint acceleration limit along
/// the timed path, so the trackers keep the rest for catching up.
const SLOT_ACCEL_FRACTION: f64 = 0.3;

/// The figures of a formation mission: what `--json` prints.
#[derive(Debug, Clone, Serialize)]
pub struct FormationReport {
    /// Every robot at rest at its final slot within the time limit, no collision, no allocation
    /// in any cycle, formation error within `formation.formation_error_limit_m`.
    pub success: bool,
    /// Mission name.
    pub mission: String,
    /// `sim`.
    pub mode: &'static str,
    /// Seed.
    pub seed: u64,
    /// Robots in the formation.
    pub robots: usize,
    /// Cycles run.
    pub cycles: u64,
    /// Mission time, s.
    pub sim_time_s: f64,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Cycles that ended after their deadline.
    pub deadline_misses: u64,
    /// Most allocations in one cycle.
    pub alloc_per_cycle_max: u64,
    /// Every robot reached its final slot.
    pub reached_goal: bool,
    /// Mission time when it did, s.
    pub time_to_goal_s: Option<f64>,
    /// Duration of the timed plan, s.
    pub planned_duration_s: f64,
    /// Wall time the planner took, s.
    pub planning_time_s: f64,
    /// States in the timed plan.
    pub plan_states: u32,
    /// Largest formation error (see the module documentation), m.
    pub formation_error_max_m: f64,
    /// Root mean square of the formation error, m.
    pub formation_error_rms_m: f64,
    /// Largest distance of a robot from its final slot at the end, m.
    pub final_slot_error_max_m: f64,
    /// Largest lag of the setpoints behind the plan's schedule, s.
    pub schedule_lag_max_s: f64,
    /// Smallest distance from a robot's disc to an obstacle surface, m.
    pub min_clearance_m: f64,
    /// Smallest gap between two robots' discs, m.
    pub min_separation_m: f64,
    /// Robot-obstacle plus robot-robot collisions.
    pub collisions: u64,
    /// Robot-obstacle collisions.
    pub obstacle_collisions: u64,
    /// Robot-robot collisions.
    pub robot_collisions: u64,
    /// Distance driven by each robot, m.
    pub path_length_m: Vec<f64>,
    /// Safe-state entries and time.
    pub safe_state: SafeStateLog,
    /// Commands the robots refused.
    pub command_faults: u64,
    /// Why the mission could not run its plan, when it could not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// A stop was asked for (SIGINT, SIGTERM) before the mission was over.
    pub interrupted: bool,
    /// The record, when one was written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record: Option<crate::report::RecordInfo>,
    /// Loop statistics.
    pub stats: StatsSummary,
}

impl FormationReport {
    /// A short summary on stderr, and the JSON line on stdout when asked.
    pub fn print(&self, json: bool) {
        eprintln!(
            "sim {}: {} — {} robots, time to goal {}, formation error max {:.3} m rms {:.3} m, \
             min clearance {:.3} m, collisions {}, {:.1} s mission in {:.2} s wall (plan {:.2} s), \
             {} cycles, {} allocations/cycle max",
            self.mission,
            if self.success { "SUCCESS" } else { "FAILED" },
            self.robots,
            self.time_to_goal_s
                .map_or("-".to_string(), |t| format!("{t:.1} s")),
            self.formation_error_max_m,
            self.formation_error_rms_m,
            self.min_clearance_m,
            self.collisions,
            self.sim_time_s,
            self.wall_time_s,
            self.planning_time_s,
            self.cycles,
            self.alloc_per_cycle_max,
        );
        if let Some(e) = &self.error {
            eprintln!("error: {e}");
        }
        if json {
            match serde_json::to_string(self) {
                Ok(s) => println!("{s}"),
                Err(e) => eprintln!("error: report not serialisable: {e}"),
            }
        }
    }
}

/// Formation-error accumulator.
#[derive(Default)]
pub(crate) struct ErrorStats {
    pub(crate) max: f64,
    pub(crate) sum_sq: f64,
    pub(crate) n: u64,
}

impl ErrorStats {
    pub(crate) fn add(&mut self, e: f64) {
        self.max = self.max.max(e);
        self.sum_sq += e * e;
        self.n += 1;
    }
    pub(crate) fn rms(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.sum_sq / self.n as f64).sqrt()
        }
    }
}

/// The plan request of a formation mission: from the mission's start to its first goal, with
/// the formation's offsets and the slot limits the single-process and the distributed mission
/// share.
pub(crate) fn plan_request(
    files: &MissionFiles,
    f: &settings::formation::FormationMission,
    seq: u64,
) -> Result<FormationPlanRequest, MissionError> {
    let mission = &files.mission;
    let goal = mission
        .goals
        .first()
        .ok_or_else(|| MissionError::Usage("the mission has no goal".into()))?;
    let mut req = FormationPlanRequest {
        seq,
        stamp_ns: 0,
        start: Pose2 {
            x: mission.start.x,
            y: mission.start.y,
            yaw: mission.start.yaw,
        },
        goal: Pose2 {
            x: goal.x,
            y: goal.y,
            yaw: f.goal_yaw_rad,
        },
        max_slot_speed_mps: f.slot_speed_fraction * f.limits.max_velocity_mps,
        max_slot_accel_mps2: SLOT_ACCEL_FRACTION * f.limits.max_acceleration_mps2,
        robots: f.offsets.len() as u32,
        ..FormationPlanRequest::default()
    };
    for (s, d) in req.offsets.iter_mut().zip(&f.offsets) {
        *s = *d;
    }
    Ok(req)
}

/// The simulated robots of a formation mission, at rest in their slots (`offsets`) of the
/// mission's start pose.
pub(crate) fn points_world(
    files: &MissionFiles,
    f: &settings::formation::FormationMission,
    offsets: &[[f64; 2]],
    obstacles: Vec<Obstacle>,
    seed: u64,
) -> PointsLockstep {
    let s = &files.mission.start;
    let start_pose = [s.x, s.y, s.yaw];
    PointsLockstep::new(PointsWorld::new(PointsSpec {
        starts: offsets.iter().map(|&d| slot(start_pose, d)).collect(),
        radius_m: f.robot_radius_m,
        max_speed_mps: files.robot.limits.max_linear_mps,
        max_accel_mps2: files.robot.limits.max_linear_accel_mps2,
        obstacles,
        position_noise_m: f.position_noise_m,
        velocity_noise_mps: f.velocity_noise_mps,
        seed,
    }))
}

/// The trajectory thread's configuration: every slot of the formation, at the mission's
/// setpoint limits (`member`: see [`FeedConfig::member`]).
pub(crate) fn feed_config(
    f: &settings::formation::FormationMission,
    period_ns: hal::Nanos,
    request_seq: u64,
    member: Option<usize>,
) -> FeedConfig {
    FeedConfig {
        period_s: nanos_to_secs(period_ns),
        offsets: f.offsets.clone(),
        limits: SetpointLimits {
            max_velocity_mps: f.limits.max_velocity_mps,
            max_acceleration_mps2: f.limits.max_acceleration_mps2,
            max_jerk_mps3: f.limits.max_jerk_mps3,
        },
        request_seq,
        member,
    }
}

/// The trajectory feed's name in the graph.
pub(crate) fn feed_name(files: &MissionFiles) -> Result<String, MissionError> {
    files
        .robot
        .graph
        .devices
        .iter()
        .find(|d| d.kind == SETPOINT_FEED)
        .map(|d| d.name.clone())
        .ok_or_else(|| {
            MissionError::Usage(format!(
                "{}: a mission of kind {} needs a device of kind {SETPOINT_FEED}",
                files.robot_path.display(),
                super::ugv::kind_name(files.mission.kind)
            ))
        })
}

/// What the picture shows.
#[derive(Debug, Default)]
struct Trace {
    obstacles: Vec<Circle>,
    radius_m: f64,
    planned: Vec<Vec<[f64; 2]>>,
    driven: Vec<Vec<[f64; 2]>>,
}

/// The formation error, the safe-state log, the lag and the goal, cycle by cycle.
struct CarryHooks {
    world: PointsLockstep,
    feed: String,
    held: SlotRef<HeldSetpoints>,
    guard: SlotRef<SafeReasons>,
    complete: SlotRef<bool>,
    offsets: Vec<[f64; 2]>,
    path: Option<TimedPath>,
    reply_wait: Duration,
    period_s: f64,
    errors: ErrorStats,
    lag_max: f64,
    safe: SafeStateLog,
    time_to_goal_s: Option<f64>,
    feed_error: Option<String>,
    trace: Trace,
    last_held: HeldSetpoints,
}

impl CarryHooks {
    fn feed<'a>(&self, lp: &'a mut Loop<PointsClock>) -> Option<&'a mut SetpointFeed> {
        lp.endpoint::<SetpointFeed>(&self.feed)
    }
}

impl Hooks<PointsClock> for CarryHooks {
    fn before_cycle(
        &mut self,
        lp: &mut Loop<PointsClock>,
        _: &mut Waiter,
    ) -> Result<(), MissionError> {
        // The world stays frozen until this period's setpoints are queued.
        let wait = self.reply_wait;
        if !self.last_held.motion_done
            && let Some(feed) = self.feed(lp)
            && !feed.wait_ready(wait)
        {
            log::warn!("the trajectory thread did not keep up within {wait:?}");
        }
        Ok(())
    }

    fn after_cycle(&mut self, lp: &mut Loop<PointsClock>, _: &mut Waiter) -> Flow {
        let held = lp.read(self.held).map_or(self.last_held, |h| *h);
        self.last_held = held;
        let reasons = lp.read(self.guard).map_or(SafeReasons::NONE, |r| *r);
        self.safe.observe(reasons.0, self.period_s);
        self.lag_max = self.lag_max.max(held.schedule_lag_s);
        let motion_start = self.feed(lp).and_then(|f| f.motion_start_ns());
        // Ground truth at the cycle's time (the world has not moved since the cycle read it).
        let truth: PointsTruth = self
            .world
            .with(PointsTruth::default(), |w| w.truth().clone());
        let now = truth.now_ns;
        if let (Some(t0), Some(p)) = (motion_start, &self.path) {
            let tau = nanos_to_secs(now.saturating_sub(t0));
            for (d, q) in self.offsets.iter().zip(&truth.positions) {
                if let Some(s) = p.slot_at(tau, *d) {
                    self.errors.add((q[0] - s[0]).hypot(q[1] - s[1]));
                }
            }
        }
        if now.is_multiple_of(100_000_000) {
            for (d, q) in self.trace.driven.iter_mut().zip(&truth.positions) {
                d.push(*q);
            }
        }
        if lp.read(self.complete).is_some_and(|c| *c) {
            self.time_to_goal_s = Some(nanos_to_secs(now));
            return Flow::Stop;
        }
        if let Some(feed) = self.feed(lp)
            && feed.state() == FeedState::Failed
        {
            self.feed_error = feed.error();
            return Flow::Stop;
        }
        Flow::Continue
    }

    fn progress(&self, _: &Loop<PointsClock>) -> Option<String> {
        Some(format!(
            "plan time {:.1} s, frame {}",
            self.last_held.path_time_s, self.last_held.frame_index
        ))
    }
}

/// Runs the mission and prints its figures; true when it succeeded.
pub fn run(
    files: &MissionFiles,
    o: &SimOptions,
    picture: Option<&PictureTarget>,
) -> Result<bool, MissionError> {
    let mut trace = Trace::default();
    let report = run_mission(files, o, &mut trace)?;
    if let Some(p) = picture {
        let t = &trace;
        p.write(&carry_picture(
            &files.mission,
            &t.obstacles,
            t.radius_m,
            &t.planned,
            &t.driven,
        ))?;
    }
    report.print(o.json);
    Ok(report.success)
}

fn run_mission(
    files: &MissionFiles,
    o: &SimOptions,
    trace: &mut Trace,
) -> Result<FormationReport, MissionError> {
    let (mission, robot) = (&files.mission, &files.robot);
    let f = mission.formation.clone().ok_or_else(|| {
        MissionError::Usage(format!(
            "{}: key `formation`: a formation_carry mission needs a [formation] section",
            files.mission_path.display()
        ))
    })?;
    let m = f.offsets.len();
    // The planning problem, checked here so that a bad start or goal is a clear error (exit 2)
    // rather than a planner that answers "blocked".
    let world_spec = planners::formation_mission::mission_world(&files.mission_path, mission, &f)?;
    let obstacles: Vec<Obstacle> = world_spec
        .obstacles
        .iter()
        .map(|o| {
            Obstacle::Circle(Circle {
                x: o.x,
                y: o.y,
                r: o.r,
            })
        })
        .collect();
    trace.obstacles = world_spec
        .obstacles
        .iter()
        .map(|o| Circle {
            x: o.x,
            y: o.y,
            r: o.r,
        })
        .collect();
    trace.radius_m = f.robot_radius_m;
    let feed_name = feed_name(files)?;
    let mut record = crate::recording::create(o.record.as_deref(), mission)?;

    let setup = files.ipc(crate::paths::run_namespace());
    let mut planner = start_planner(
        "formation-planner",
        &files.mission_path,
        &setup,
        &[],
        &ipc::catalogue::FORMATION_PING,
        &ipc::catalogue::FORMATION_PONG,
    )?;

    // The world: every robot at rest in its slot of the start pose.
    let period_ns = robot.period_ns();
    let world = points_world(files, &f, &f.offsets, obstacles, mission.seed);
    let request_seq = 1;
    let mut devices = TeamDevices {
        world: world.clone(),
        feed: feed_config(&f, period_ns, request_seq, None),
        ipc: setup.clone(),
    };
    let ctx = BuildContext {
        robot,
        mission: Some(mission),
        goals: &mission.goals,
        period_ns,
    };
    // The trajectory thread (a device of the graph) subscribes to plans before the request goes
    // out.
    let graph = build_graph::<tasks::AnyTask>(&robot.graph, &ctx, &mut devices, &setup)
        .map_err(|e| MissionError::graph(&files.robot_path, e))?;
    let mut lp = ControlLoop::new(world.clock(), graph, false)
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    lp.activate()
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    if let Some(r) = record.as_mut() {
        r.attach(&mut lp, "formation_carry", &robot.name)?;
    }
    let req = plan_request(files, &f, request_seq)?;
    let node = ipc::open_node(
        &format!("formation-request-{}", std::process::id()),
        setup.config.as_deref(),
    )?;
    // Kept until the run ends: a sample lives in its publisher's memory.
    let requests =
        ipc::catalogue::FORMATION_PLAN_REQUEST.publisher(&node, &setup.namespace, &setup.robot)?;
    requests
        .send_copy(req)
        .map_err(|e| MissionError::Runtime(format!("formation plan request not sent: {e:?}")))?;
    let wall = Instant::now();

    // The world stays frozen while the planner plans.
    let feed = lp
        .endpoint::<SetpointFeed>(&feed_name)
        .ok_or_else(|| MissionError::Runtime("the setpoint feed is not a setpoint feed".into()))?;
    if !feed.wait_ready(PLAN_WAIT) {
        return Err(MissionError::Runtime(format!(
            "the formation planner sent no plan within {PLAN_WAIT:?}"
        )));
    }
    let planning_wall_s = wall.elapsed().as_secs_f64();
    let path = feed.path();
    let feed_failed = feed.state() == FeedState::Failed;
    let mut error = feed.error();
    if let Some(p) = &path {
        trace.planned = f
            .offsets
            .iter()
            .map(|&d| p.poses.iter().map(|&q| slot(q, d)).collect())
            .collect();
    }
    trace.driven = vec![Vec::new(); m];

    let mut hooks = CarryHooks {
        world: world.clone(),
        feed: feed_name,
        held: need_slot(
            &lp,
            files,
            "setpoints.held",
            "held setpoints (a formation_setpoints task)",
        )?,
        guard: need_slot(&lp, files, "guard.reasons", "a formation_guard task")?,
        complete: need_slot(&lp, files, "goal.complete", "a formation_goal task")?,
        offsets: f.offsets.clone(),
        path: path.clone(),
        reply_wait: Duration::from_millis(mission.sim.planner_reply_wait_ms),
        period_s: nanos_to_secs(period_ns),
        errors: ErrorStats::default(),
        lag_max: 0.0,
        safe: SafeStateLog::default(),
        time_to_goal_s: None,
        feed_error: None,
        trace: std::mem::take(trace),
        last_held: HeldSetpoints::default(),
    };
    let mut waiter = Waiter::new(Pacing::Lockstep {
        reply_wait: hooks.reply_wait,
    });
    let outcome = if feed_failed {
        None
    } else {
        Some(drive(
            &mut lp,
            &mut hooks,
            &mut waiter,
            0,
            secs_to_nanos(mission.duration_s),
            crate::signals::stop_flag(),
        )?)
    };
    *trace = std::mem::take(&mut hooks.trace);
    if hooks.feed_error.is_some() {
        error = hooks.feed_error.take();
    }
    let command_faults = (0..m)
        .filter_map(|i| {
            lp.endpoint::<runtime::hardware::PointRobotEndpoint<sim_hal::points::SimPointRobot>>(
                &format!("robot{i}"),
            )
            .map(|r| r.command_faults())
        })
        .sum();
    let stats = lp.summary();
    let sink = lp.shut_down();
    planner.stop();
    drop(requests);
    if feed_failed && error.is_none() {
        error = Some("the trajectory thread failed".into());
    }
    let record_info = match record {
        Some(mut r) => {
            r.detach(sink);
            Some(r.finish()?)
        }
        None => None,
    };
    let truth = world.with(PointsTruth::default(), |w| w.truth().clone());
    let final_slot_error = path.as_ref().map_or(f64::INFINITY, |p| {
        f.offsets
            .iter()
            .zip(&truth.positions)
            .filter_map(|(d, q)| {
                p.slot_at(p.duration_s(), *d)
                    .map(|s| (q[0] - s[0]).hypot(q[1] - s[1]))
            })
            .fold(0.0, f64::max)
    });
    let collisions = truth.obstacle_collisions + truth.robot_collisions;
    let reached = hooks.time_to_goal_s.is_some();
    let interrupted = outcome.is_some_and(|o| o.interrupted);
    let plan_states = path.as_ref().map_or(0, |p| p.t_s.len() as u32);
    Ok(FormationReport {
        success: reached
            && collisions == 0
            && stats.alloc_per_cycle_max == 0
            && hooks.errors.max <= f.formation_error_limit_m
            && error.is_none()
            && !interrupted,
        mission: mission.name.clone(),
        mode: "sim",
        seed: mission.seed,
        robots: m,
        cycles: stats.cycles,
        sim_time_s: nanos_to_secs(truth.now_ns),
        wall_time_s: wall.elapsed().as_secs_f64(),
        deadline_misses: stats.deadline_misses,
        alloc_per_cycle_max: stats.alloc_per_cycle_max,
        reached_goal: reached,
        time_to_goal_s: hooks.time_to_goal_s,
        planned_duration_s: path.as_ref().map_or(0.0, TimedPath::duration_s),
        planning_time_s: planning_wall_s,
        plan_states,
        formation_error_max_m: hooks.errors.max,
        formation_error_rms_m: hooks.errors.rms(),
        final_slot_error_max_m: final_slot_error,
        schedule_lag_max_s: hooks.lag_max,
        min_clearance_m: truth.min_clearance_m,
        min_separation_m: truth.min_separation_m,
        collisions,
        obstacle_collisions: truth.obstacle_collisions,
        robot_collisions: truth.robot_collisions,
        path_length_m: truth.path_length_m.clone(),
        safe_state: hooks.safe.clone(),
        command_faults,
        error,
        interrupted,
        record: record_info,
        stats,
    })
}
