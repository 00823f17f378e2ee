//! `onboard formation-member MISSION --ns NS --member I --epoch-unix-ns E --report FILE`: one
//! robot of a distributed formation, started by the coordinator (as it would run on the robot's
//! own computer).
//!
//! The controller is a one-robot formation graph (`config/robots/formation_member.toml`) in its
//! own iceoryx2 namespace, paced in real time on the team's mission clock: mission time 0 is the
//! Unix time `E`, the same for every robot (on one computer exactly; across computers as well as
//! their clocks are synchronised). The plan comes in through the robot's bridge with the team's
//! start time; the robot's state goes out through it. Until SIGTERM (or the mission's duration),
//! the world is this robot alone, simulated beside the loop, and after every cycle the process
//! takes its ground truth: its formation error against the plan at the team's start, its
//! clearance, its contacts. On stop it writes them to `FILE` as one JSON object.

use std::path::{Path, PathBuf};

use drivers::clock::{MonotonicClock, monotonic_now};
use hal::clock::nanos_to_secs;
use ipc::SafeReasons;
use runtime::assemble::build_graph;
use runtime::{BuildContext, ControlLoop};
use serde::{Deserialize, Serialize};
use settings::world::Obstacle;
use sim_hal::paced::PacedClock;
use sim_hal::points::PointsTruth;
use tasks::formation::{FeedState, HeldSetpoints, SetpointFeed};

use super::super::formation_carry::{ErrorStats, feed_config, feed_name, points_world};
use super::super::ugv::{MissionFiles, need_slot};
use super::{REQUEST_SEQ, mission_obstacles, team};
use crate::error::MissionError;
use crate::report::SafeStateLog;
use crate::sim::TeamDevices;

/// What the coordinator starts a member with.
#[derive(Debug, Clone)]
pub struct MemberArgs {
    /// The distributed mission.
    pub mission: PathBuf,
    /// This robot's iceoryx2 namespace.
    pub namespace: String,
    /// Its slot in `formation.offsets`.
    pub member: usize,
    /// Unix time of mission time 0, ns.
    pub epoch_unix_ns: u64,
    /// Where to write the report.
    pub report: PathBuf,
}

/// One robot's ground truth and loop figures (the file the coordinator reads).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MemberReport {
    /// The robot's name.
    pub name: String,
    /// Its slot.
    pub member: usize,
    /// Cycles run.
    pub cycles: u64,
    /// Cycles that ended after their deadline.
    pub deadline_misses: u64,
    /// Most allocations in one cycle.
    pub alloc_per_cycle_max: u64,
    /// Wake-up jitter, 99th percentile, µs.
    pub jitter_p99_us: f64,
    /// Cycle compute time, 99th percentile, µs.
    pub compute_p99_us: f64,
    /// When the motion started, mission time, s (the plan's common start).
    pub motion_start_s: Option<f64>,
    /// Largest formation error (true position against its slot on the plan), m.
    pub formation_error_max_m: f64,
    /// Sum of the squared formation errors, m², over `error_samples` samples (the team's root
    /// mean square is pooled from these).
    pub formation_error_sum_sq_m2: f64,
    /// Formation error samples (one per cycle from the start).
    pub error_samples: u64,
    /// Distance from its final slot at the end, m.
    pub final_slot_error_m: f64,
    /// Smallest distance from its disc to an obstacle surface, m (every 1 ms of world time).
    pub min_clearance_m: f64,
    /// Contacts with obstacles.
    pub obstacle_collisions: u64,
    /// Distance driven, m.
    pub path_length_m: f64,
    /// Mission time when it came to rest on its final slot, s.
    pub time_to_goal_s: Option<f64>,
    /// Largest lag of the setpoints behind the plan's schedule, s.
    pub schedule_lag_max_s: f64,
    /// Times the guard braked.
    pub safe_entries: u64,
    /// Mission time braking, s.
    pub safe_time_s: f64,
    /// Reasons seen (`ipc::SafeReason` bits).
    pub safe_reasons_seen: u32,
    /// Why the trajectory thread failed, when it did.
    pub feed_error: Option<String>,
    /// Mission time at the end, s.
    pub end_s: f64,
}

/// Runs the member until SIGTERM or the mission's duration; writes its report.
pub fn main(args: &MemberArgs) -> Result<(), MissionError> {
    crate::signals::install();
    let mut files = MissionFiles::load(&args.mission)?;
    let (f, t) = team(&files)?;
    let (f, t) = (f.clone(), t.clone());
    let i = args.member;
    let name = t.members.get(i).cloned().ok_or_else(|| {
        MissionError::Usage(format!(
            "--member {i}: the mission's team has {} robots",
            t.members.len()
        ))
    })?;
    let d = f.offsets[i];
    // The controller sees a one-robot formation: its own slot (the trajectory thread still
    // times every slot, see FeedConfig::member).
    if let Some(mf) = files.mission.formation.as_mut() {
        mf.offsets = vec![d];
    }
    files.robot.name.clone_from(&name);
    let setup = files.ipc(args.namespace.clone());
    let period_ns = files.robot.period_ns();
    let obstacles: Vec<Obstacle> = mission_obstacles(&files, &f)?;
    // Each robot's own noise: the robots are not one random process.
    let seed = files.mission.seed.wrapping_add(i as u64);
    let world = points_world(&files, &f, &[d], obstacles, seed);
    let feed_name = feed_name(&files)?;
    let mut devices = TeamDevices {
        world: world.clone(),
        feed: feed_config(&f, period_ns, REQUEST_SEQ, Some(i)),
        ipc: setup.clone(),
    };
    let ctx = BuildContext {
        robot: &files.robot,
        mission: Some(&files.mission),
        goals: &files.mission.goals,
        period_ns,
    };
    let graph = build_graph::<tasks::AnyTask>(&files.robot.graph, &ctx, &mut devices, &setup)
        .map_err(|e| MissionError::graph(&files.robot_path, e))?;
    let clock = PacedClock::since(
        world.clone(),
        MonotonicClock,
        epoch_on_monotonic(args.epoch_unix_ns)?,
    );
    let mut lp =
        ControlLoop::new(clock, graph, true).map_err(|e| MissionError::Runtime(e.to_string()))?;
    let held = need_slot::<_, HeldSetpoints>(
        &lp,
        &files,
        "setpoints.held",
        "held setpoints (a formation_setpoints task)",
    )?;
    let guard =
        need_slot::<_, SafeReasons>(&lp, &files, "guard.reasons", "a formation_guard task")?;
    let complete = need_slot::<_, bool>(&lp, &files, "goal.complete", "a formation_goal task")?;
    lp.between_cycles();
    lp.activate()
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    log::info!(
        "formation member {name} ({i}) running in namespace {}",
        args.namespace
    );

    let period_s = nanos_to_secs(period_ns);
    let end = hal::clock::secs_to_nanos(files.mission.duration_s);
    let mut errors = ErrorStats::default();
    let mut safe = SafeStateLog::default();
    let mut lag_max: f64 = 0.0;
    let mut time_to_goal_s = None;
    let mut path = None;
    let mut feed_error = None;
    let mut last_held = HeldSetpoints::default();
    let mut truth = PointsTruth::default();
    // The first cycle on the team's grid (a whole number of periods of mission time), where
    // the plan's common start lies: frame k then applies at start + k periods on every robot.
    let first = (hal::Clock::now(lp.clock()) / period_ns + 1) * period_ns;
    lp.start_at(first);
    lp.sleep();
    while !crate::signals::stop_requested() {
        lp.cycle();
        lp.log_events();
        lp.between_cycles();
        last_held = lp.read(held).map_or(last_held, |h| *h);
        lag_max = lag_max.max(last_held.schedule_lag_s);
        safe.observe(lp.read(guard).map_or(0, |r| r.0), period_s);
        truth = world.with(PointsTruth::default(), |w| w.truth().clone());
        let feed = lp.endpoint::<SetpointFeed>(&feed_name);
        let motion_start = feed.as_ref().and_then(|f| f.motion_start_ns());
        if path.is_none() {
            path = feed.as_ref().and_then(|f| f.path());
        }
        if feed
            .as_ref()
            .is_some_and(|f| f.state() == FeedState::Failed)
            && feed_error.is_none()
        {
            feed_error = feed.and_then(|f| f.error());
            log::error!("formation member {name}: the trajectory thread failed");
        }
        if let (Some(t0), Some(p), Some(q)) = (motion_start, &path, truth.positions.first()) {
            let tau = nanos_to_secs(truth.now_ns.saturating_sub(t0));
            if let Some(s) = p.slot_at(tau, d) {
                errors.add((q[0] - s[0]).hypot(q[1] - s[1]));
            }
        }
        if time_to_goal_s.is_none() && lp.read(complete).is_some_and(|c| *c) {
            time_to_goal_s = Some(nanos_to_secs(truth.now_ns));
            log::info!("formation member {name}: at rest on its final slot");
        }
        if truth.now_ns >= end {
            break;
        }
        lp.sleep();
    }
    lp.safe_state();
    let stats = lp.summary();
    let motion_start_s = lp
        .endpoint::<SetpointFeed>(&feed_name)
        .and_then(|f| f.motion_start_ns())
        .map(nanos_to_secs);
    lp.shut_down();
    let final_slot_error_m = match (&path, truth.positions.first()) {
        (Some(p), Some(q)) => p
            .slot_at(p.duration_s(), d)
            .map_or(f64::INFINITY, |s| (q[0] - s[0]).hypot(q[1] - s[1])),
        _ => f64::INFINITY,
    };
    let report = MemberReport {
        name,
        member: i,
        cycles: stats.cycles,
        deadline_misses: stats.deadline_misses,
        alloc_per_cycle_max: stats.alloc_per_cycle_max,
        jitter_p99_us: stats.jitter_us.p99,
        compute_p99_us: stats.compute_us.p99,
        motion_start_s,
        formation_error_max_m: errors.max,
        formation_error_sum_sq_m2: errors.sum_sq,
        error_samples: errors.n,
        final_slot_error_m,
        min_clearance_m: truth.min_clearance_m,
        obstacle_collisions: truth.obstacle_collisions,
        path_length_m: truth.path_length_m.first().copied().unwrap_or(0.0),
        time_to_goal_s,
        schedule_lag_max_s: lag_max,
        safe_entries: safe.entries,
        safe_time_s: safe.time_s,
        safe_reasons_seen: safe.reasons_seen,
        feed_error,
        end_s: nanos_to_secs(truth.now_ns),
    };
    write_report(&args.report, &report)
}

/// Mission time 0 on this computer's monotonic clock: the Unix epoch `epoch_unix_ns` less the
/// offset between the two clocks now (read back to back; both run at the same rate).
fn epoch_on_monotonic(epoch_unix_ns: u64) -> Result<u64, MissionError> {
    let unix_now = bridge::clock::unix_ns();
    let mono_now = monotonic_now();
    let since = unix_now.checked_sub(epoch_unix_ns).ok_or_else(|| {
        MissionError::Usage(format!(
            "--epoch-unix-ns {epoch_unix_ns}: in the future (now {unix_now}); the team's mission \
             clock starts when the coordinator starts the robots"
        ))
    })?;
    mono_now.checked_sub(since).ok_or_else(|| {
        MissionError::Usage(format!(
            "--epoch-unix-ns {epoch_unix_ns}: before this computer booted"
        ))
    })
}

fn write_report(path: &Path, r: &MemberReport) -> Result<(), MissionError> {
    let text = serde_json::to_string(r)
        .map_err(|e| MissionError::Runtime(format!("the member report does not serialise: {e}")))?;
    // Written whole, then renamed: the coordinator never reads half a report.
    let tmp = path.with_extension("part");
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            MissionError::Runtime(format!("{}: cannot write the report: {e}", path.display()))
        })
}
