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

use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use controller::events::log_event;
use controller::formation::{
    FeedConfig, FeedState, FormationLoop, FormationTaskConfig, MAX_ROBOTS, PointFleet, PointState,
    SetpointFeed, SetpointLimits, TimedPath, task_names,
};
use controller::runtime::StatsSummary;
use hal::clock::{NANOS_PER_SEC, Nanos, nanos_to_secs, secs_to_nanos};
use hal::{ErrorKind, Reading};
use ipc::node::{publisher, subscriber};
use ipc::{FormationPlan, FormationPlanRequest, Ping, Pong, Pose2, services};
use pictures::carry_picture;
use serde::Serialize;
use settings::mission::TaskName;
use settings::world::{Circle, Obstacle};
use sim_hal::points::{PointsFleet, PointsLockstep, PointsSpec, PointsWorld};

use crate::child::{ChildProcess, PLANNER_START_TIMEOUT};
use crate::error::CliError;
use crate::formation_planner::mission_world;
use crate::report::SafeStateLog;
use crate::{paths, signals};

/// Wall time the planner gets for the plan (CBP-RRT on a cluttered world takes seconds).
const PLAN_WAIT: Duration = Duration::from_secs(120);

/// Compute budget of every formation task, ns (each measures a few µs in release builds).
const TASK_BUDGET_NS: Nanos = 50_000;

/// Slots accelerate, brake and turn at this fraction of the setpoint acceleration limit along
/// the timed path, so the trackers keep the rest for catching up.
const SLOT_ACCEL_FRACTION: f64 = 0.3;

/// Mission time between progress lines.
const PROGRESS_EVERY_NS: Nanos = 10 * NANOS_PER_SEC;

/// Whether the mission at `mission_path` is a formation mission.
pub fn is_formation_carry(mission_path: &Path) -> Result<bool, CliError> {
    let (mission, _) = settings::load_mission(mission_path)?;
    Ok(mission.tasks.contains(&TaskName::FormationCarry))
}

/// The simulated fleet as the controller's device trait.
struct SimFleet(PointsFleet);

impl PointFleet for SimFleet {
    fn read(&mut self, i: usize, now: Nanos) -> Reading<PointState> {
        let r = self.0.read(i, now);
        Reading {
            value: PointState {
                p: [r.value.x_m, r.value.y_m],
                v: [r.value.vx_mps, r.value.vy_mps],
            },
            status: r.status,
            stamp_ns: r.stamp_ns,
        }
    }

    fn command(&mut self, i: usize, accel: [f64; 2], _now: Nanos) -> Result<(), ErrorKind> {
        self.0.command(i, accel)
    }
}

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
struct ErrorStats {
    max: f64,
    sum_sq: f64,
    n: u64,
}

impl ErrorStats {
    fn add(&mut self, e: f64) {
        self.max = self.max.max(e);
        self.sum_sq += e * e;
        self.n += 1;
    }
    fn rms(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            (self.sum_sq / self.n as f64).sqrt()
        }
    }
}

/// Runs the mission; exit 0 on success, 1 on failure.
pub fn run(mission_path: &Path, json: bool, svg: Option<&Path>) -> Result<ExitCode, CliError> {
    let mut trace = Trace::default();
    let report = run_mission(mission_path, &mut trace)?;
    if let Some(p) = svg {
        let (mission, _) = settings::load_mission(mission_path)?;
        let t = &trace;
        let picture = carry_picture(&mission, &t.obstacles, t.radius_m, &t.planned, &t.driven);
        pictures::write(p, &picture)
            .map_err(|e| CliError::Runtime(format!("cannot write picture: {e}")))?;
        eprintln!("picture written to {}", p.display());
    }
    report.print(json);
    Ok(crate::error::outcome(report.success))
}

/// What the picture shows.
#[derive(Debug, Default)]
pub struct Trace {
    /// Obstacles.
    pub obstacles: Vec<Circle>,
    /// Robot radius, m.
    pub radius_m: f64,
    /// Planned slot paths, per robot.
    pub planned: Vec<Vec<[f64; 2]>>,
    /// True paths, per robot.
    pub driven: Vec<Vec<[f64; 2]>>,
}

/// Runs the mission and returns its figures.
pub fn run_mission(mission_path: &Path, trace: &mut Trace) -> Result<FormationReport, CliError> {
    signals::install();
    let (mission, robot) = settings::load_mission(mission_path)?;
    let f = mission.formation.clone().ok_or_else(|| {
        CliError::Usage(format!(
            "{}: key `formation`: the formation_carry task set needs a [formation] section",
            mission_path.display()
        ))
    })?;
    let m = f.offsets.len();
    if m > MAX_ROBOTS {
        return Err(CliError::Usage(format!(
            "{}: key `formation.offsets`: at most {MAX_ROBOTS} robots",
            mission_path.display()
        )));
    }
    // The planning problem, checked here so that a bad start or goal is a clear error (exit 2)
    // rather than a planner that answers "blocked".
    let world_spec = mission_world(mission_path, &mission, &f)?;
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

    let ns = paths::run_namespace();
    let iox = paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(
        &format!("formation-controller-{}", std::process::id()),
        iox.as_deref(),
    )?;
    let rb = robot.name.clone();
    let requests =
        publisher::<FormationPlanRequest>(&node, &ns, &rb, services::FORMATION_PLAN_REQUEST, 4)?;
    let pings = publisher::<Ping>(&node, &ns, &rb, services::FORMATION_PING, 8)?;
    let pongs = subscriber::<Pong>(&node, &ns, &rb, services::FORMATION_PONG, 8)?;
    let mut planner = ChildProcess::spawn("formation-planner", mission_path, &ns)?;
    if !handshake(&pings, &pongs, PLANNER_START_TIMEOUT) {
        return Err(CliError::Runtime(format!(
            "the formation planner did not answer within {PLANNER_START_TIMEOUT:?}"
        )));
    }

    // The trajectory thread, with its own node and plan subscriber, before the request goes out.
    let period_ns = secs_to_nanos(1.0 / robot.control.rate_hz).max(1);
    let limits = SetpointLimits {
        max_velocity_mps: f.limits.max_velocity_mps,
        max_acceleration_mps2: f.limits.max_acceleration_mps2,
        max_jerk_mps3: f.limits.max_jerk_mps3,
    };
    let request_seq = 1;
    let (feed_ns, feed_rb, feed_iox) = (ns.clone(), rb.clone(), iox.clone());
    let feed = SetpointFeed::spawn(
        FeedConfig {
            period_s: nanos_to_secs(period_ns),
            offsets: f.offsets.clone(),
            limits,
            request_seq,
        },
        move || {
            let node = ipc::open_node(
                &format!("formation-trajectory-{}", std::process::id()),
                feed_iox.as_deref(),
            )?;
            let plans = subscriber::<FormationPlan>(
                &node,
                &feed_ns,
                &feed_rb,
                services::FORMATION_PLAN,
                2,
            )?;
            Ok(move || {
                // Keep the node alive as long as the subscriber.
                let _ = &node;
                match plans.receive() {
                    Ok(Some(s)) => Some(*s),
                    _ => None,
                }
            })
        },
    )?;
    let goal = mission
        .goals
        .first()
        .ok_or_else(|| CliError::Usage("the mission has no goal".into()))?;
    let mut req = FormationPlanRequest {
        seq: request_seq,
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
        robots: m as u32,
        ..FormationPlanRequest::default()
    };
    for (slot, d) in req.offsets.iter_mut().zip(&f.offsets) {
        *slot = *d;
    }
    requests
        .send_copy(req)
        .map_err(|e| CliError::Runtime(format!("formation plan request not sent: {e:?}")))?;

    // The world: every robot at rest in its slot of the start pose.
    let start_pose = [mission.start.x, mission.start.y, mission.start.yaw];
    let starts: Vec<[f64; 2]> = f
        .offsets
        .iter()
        .map(|&d| controller::formation::trajectory::slot(start_pose, d))
        .collect();
    let world = PointsLockstep::new(PointsWorld::new(PointsSpec {
        starts,
        radius_m: f.robot_radius_m,
        max_speed_mps: robot.limits.max_linear_mps,
        max_accel_mps2: robot.limits.max_linear_accel_mps2,
        obstacles,
        position_noise_m: f.position_noise_m,
        velocity_noise_mps: f.velocity_noise_mps,
        seed: mission.seed,
    }));
    let names = task_names(m);
    let budgets_ns = [TASK_BUDGET_NS; 8];
    let config = FormationTaskConfig {
        period_ns,
        robots: m,
        kp: f.kp,
        kd: f.kd,
        max_accel_mps2: robot.limits.max_linear_accel_mps2,
        reading_timeout_ns: secs_to_nanos(robot.control.odometry_timeout_s),
        goal_tolerance_m: f.goal_tolerance_m,
        goal_speed_mps: 0.05,
        budgets_ns,
    };
    let mut lp = FormationLoop::new(world.clock(), SimFleet(world.fleet()), feed, &config);
    let wall = Instant::now();

    // The world stays frozen while the planner plans.
    if !lp.source().wait_ready(PLAN_WAIT) {
        return Err(CliError::Runtime(format!(
            "the formation planner sent no plan within {PLAN_WAIT:?}"
        )));
    }
    let planning_wall_s = wall.elapsed().as_secs_f64();
    let path: Option<TimedPath> = lp.source().path();
    let mut error = lp.source().error();
    if let Some(p) = &path {
        trace.planned = f
            .offsets
            .iter()
            .map(|&d| {
                p.poses
                    .iter()
                    .map(|&q| controller::formation::trajectory::slot(q, d))
                    .collect()
            })
            .collect();
    }
    trace.driven = vec![Vec::new(); m];

    let reply_wait = Duration::from_millis(mission.sim.planner_reply_wait_ms);
    let duration_ns = secs_to_nanos(mission.duration_s);
    let period_s = nanos_to_secs(period_ns);
    let mut errors = ErrorStats::default();
    let mut lag_max: f64 = 0.0;
    let mut safe = SafeStateLog::default();
    let mut time_to_goal = None;
    let mut next_progress = PROGRESS_EVERY_NS;
    let feed_failed = lp.source().state() == FeedState::Failed;
    loop {
        if feed_failed {
            break;
        }
        let now = world.with(0, |w| w.now());
        let motion_done = lp.outputs().motion_done;
        if !motion_done && !lp.source().wait_ready(reply_wait) {
            log::warn!("the trajectory thread did not keep up within {reply_wait:?}");
        }
        lp.cycle();
        for e in lp.events().as_slice() {
            log_event(e, &names);
        }
        lp.clear_events();
        let out = *lp.outputs();
        safe.observe(out.safe_state, period_s);
        lag_max = lag_max.max(out.schedule_lag_s);
        // Ground truth at the cycle's time (the world has not moved since the cycle read it).
        let truth = world.with(None, |w| Some(w.truth().clone()));
        if let (Some(t0), Some(p), Some(truth)) = (lp.motion_start_ns(), &path, &truth) {
            let tau = nanos_to_secs(now.saturating_sub(t0));
            for (d, q) in f.offsets.iter().zip(&truth.positions) {
                if let Some(s) = p.slot_at(tau, *d) {
                    errors.add((q[0] - s[0]).hypot(q[1] - s[1]));
                }
            }
        }
        if now.is_multiple_of(100_000_000)
            && let Some(t) = &truth
        {
            for (d, q) in trace.driven.iter_mut().zip(&t.positions) {
                d.push(*q);
            }
        }
        if out.mission_complete {
            time_to_goal = Some(nanos_to_secs(now));
            break;
        }
        if lp.source().state() == FeedState::Failed {
            error = lp.source().error();
            break;
        }
        if now >= duration_ns || signals::stop_requested() {
            break;
        }
        if now >= next_progress {
            next_progress += PROGRESS_EVERY_NS;
            log::info!(
                "t={:.0}s plan time {:.1} s, frame {}",
                nanos_to_secs(now),
                out.path_time_s,
                out.frame_index
            );
        }
        lp.sleep();
    }
    lp.stop_robots();
    planner.stop();
    if feed_failed && error.is_none() {
        error = Some("the trajectory thread failed".into());
    }
    let truth = world
        .with(None, |w| Some(w.truth().clone()))
        .unwrap_or_default();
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
    let stats = lp.stats().summary(&names, &budgets_ns[..names.len()]);
    let collisions = truth.obstacle_collisions + truth.robot_collisions;
    let reached = lp.tasks().mission_complete();
    let plan_states = path.as_ref().map_or(0, |p| p.t_s.len() as u32);
    Ok(FormationReport {
        success: reached
            && collisions == 0
            && stats.alloc_per_cycle_max == 0
            && errors.max <= f.formation_error_limit_m
            && error.is_none(),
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
        time_to_goal_s: time_to_goal,
        planned_duration_s: path.as_ref().map_or(0.0, TimedPath::duration_s),
        planning_time_s: planning_wall_s,
        plan_states,
        formation_error_max_m: errors.max,
        formation_error_rms_m: errors.rms(),
        final_slot_error_max_m: final_slot_error,
        schedule_lag_max_s: lag_max,
        min_clearance_m: truth.min_clearance_m,
        min_separation_m: truth.min_separation_m,
        collisions,
        obstacle_collisions: truth.obstacle_collisions,
        robot_collisions: truth.robot_collisions,
        path_length_m: truth.path_length_m.clone(),
        safe_state: safe,
        command_faults: lp.command_faults(),
        error,
        stats,
    })
}

/// Pings (sequence 0) until the planner answers or `timeout` of wall time passes.
fn handshake(
    pings: &iceoryx2::port::publisher::Publisher<ipc::Transport, Ping, ()>,
    pongs: &iceoryx2::port::subscriber::Subscriber<ipc::Transport, Pong, ()>,
    timeout: Duration,
) -> bool {
    let start = Instant::now();
    while start.elapsed() < timeout {
        let _ = pings.send_copy(Ping {
            seq: 0,
            stamp_ns: 0,
        });
        let until = Instant::now() + Duration::from_millis(20);
        while Instant::now() < until {
            if let Ok(Some(_)) = pongs.receive() {
                return true;
            }
            std::thread::sleep(Duration::from_micros(200));
        }
    }
    false
}
