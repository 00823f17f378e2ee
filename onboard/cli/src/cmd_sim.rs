//! `onboard sim`: a lock-step mission. The world advances only when the controller sleeps, and
//! not past a question to the planner until it has answered (or a wall-time wait ran out).

use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use controller::events::log_event;
use controller::ports::ControllerPorts;
use controller::ugv::{TASK_NAMES, UgvTaskConfig};
use controller::ugv_loop::UgvLoop;
use hal::clock::{nanos_to_secs, secs_to_nanos};
use ipc::{IpcNode, MapUpdate, services};
use pictures::{MissionTrace, mission_picture};
use settings::{MissionConfig, RobotConfig};
use sim_hal::{LockstepClock, LockstepWifi, LockstepWorld, SimBase, UgvWorld};

use crate::child::{PLANNER_START_TIMEOUT, start_planner};
use crate::error::CliError;
use crate::report::{
    FinalTruth, MissionReport, RunFacts, SafeStateLog, create_record, finish_record,
};
use crate::{paths, signals};

/// Mission time between progress lines.
const PROGRESS_EVERY_NS: u64 = 10_000_000_000;

/// Runs the mission at `mission_path`; exit 0 on success, 1 on failure.
pub fn run(
    mission_path: &Path,
    json: bool,
    record: Option<&Path>,
    svg: Option<&Path>,
) -> Result<ExitCode, CliError> {
    if crate::cmd_doa_eval::is_doa_eval(mission_path)? {
        return crate::cmd_doa_eval::run(mission_path, json, record, svg);
    }
    if crate::cmd_formation_carry::is_formation_carry(mission_path)? {
        return crate::cmd_formation_carry::run(mission_path, json, svg);
    }
    let mut trace = MissionTrace::default();
    let report = run_mission(mission_path, record, &mut trace)?;
    if let Some(p) = svg {
        let (mission, robot) = settings::load_mission(mission_path)?;
        pictures::write(
            p,
            &mission_picture(&mission, robot.geometry.radius_m, &trace),
        )
        .map_err(|e| CliError::Runtime(format!("cannot write picture: {e}")))?;
        eprintln!("picture written to {}", p.display());
    }
    report.print(json);
    Ok(crate::error::outcome(report.success))
}

/// The simulated UGV loop of a lock-step mission.
pub type SimLoop = UgvLoop<LockstepClock, SimBase, LockstepWifi>;

/// What a mission runner adds to the plain lock-step mission (an operator station, scoring):
/// its endpoints are opened with the run's, and it sees every cycle with the world frozen.
pub trait CycleObserver {
    /// Start-up, on the controller's node and the run's namespace.
    fn open(&mut self, _node: &IpcNode, _namespace: &str, _robot: &str) -> Result<(), CliError> {
        Ok(())
    }
    /// After each cycle, with the ground truth at the cycle's read.
    fn after_cycle(&mut self, _lp: &SimLoop, _truth: &sim_hal::Truth) {}
    /// After the last cycle, before the planner stops.
    fn after_run(&mut self) {}
}

/// The plain mission observes nothing.
impl CycleObserver for () {}

/// Runs the mission and returns its report.
pub fn run_mission(
    mission_path: &Path,
    record: Option<&Path>,
    trace: &mut MissionTrace,
) -> Result<MissionReport, CliError> {
    signals::install();
    let (mission, robot) = settings::load_mission(mission_path)?;
    run_lockstep(mission_path, &mission, &robot, record, trace, &mut ())
}

/// Runs `mission` with `robot` (read from `mission_path`, perhaps changed by the caller) in
/// lock-step, with `observer` beside the loop, and returns its report.
pub fn run_lockstep(
    mission_path: &Path,
    mission: &MissionConfig,
    robot: &RobotConfig,
    record: Option<&Path>,
    trace: &mut MissionTrace,
    observer: &mut dyn CycleObserver,
) -> Result<MissionReport, CliError> {
    let ns = paths::run_namespace();
    let iox_cfg = paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(
        &format!("controller-{}", std::process::id()),
        iox_cfg.as_deref(),
    )?;
    let mut ports = ControllerPorts::open(&node, iox_cfg.as_deref(), &ns, &robot.name)?;
    let map_pub =
        ipc::node::publisher::<MapUpdate>(&node, &ns, &robot.name, services::MAP_UPDATE, 8)?;
    observer.open(&node, &ns, &robot.name)?;
    let mut planner = start_planner(mission_path, &ns, &mut ports)?;

    let config = UgvTaskConfig::new(robot, &mission.goals);
    let mut sink = create_record(record, mission, &config)?;
    let world = LockstepWorld::new(UgvWorld::new(mission, robot));
    let wifi = world.wifi(crate::cmd_doa_eval::mission_wifi(
        mission_path,
        mission,
        robot,
    )?);
    let mut lp: SimLoop = UgvLoop::new(
        world.clock(),
        world.base(),
        wifi,
        &config,
        sink.is_some(),
        false,
    );
    let reply_wait = Duration::from_millis(mission.sim.planner_reply_wait_ms);
    let duration_ns = secs_to_nanos(mission.duration_s);
    let kill_at = mission.faults.planner_kill_at_s.map(secs_to_nanos);
    let restart_at = mission.faults.planner_restart_at_s.map(secs_to_nanos);
    let (mut killed, mut restarted) = (false, false);
    let period_s = nanos_to_secs(config.period_ns);
    let mut safe = SafeStateLog::default();
    let mut planner_responsive = true;
    let mut map_epoch = 0u64;
    let mut plans_received = 0u64;
    let mut time_to_goal = None;
    let mut next_progress = PROGRESS_EVERY_NS;
    let wall = Instant::now();

    loop {
        let now = world.with(0, |w| w.now());
        if kill_at.is_some_and(|t| now >= t) && !killed {
            killed = true;
            planner.kill();
        }
        if restart_at.is_some_and(|t| now >= t) && !restarted {
            restarted = true;
            planner.restart()?;
            planner_responsive = ports.handshake(PLANNER_START_TIMEOUT);
        }
        // The mapping side: world changes reach the planner before the next cycle.
        let mut expect_epoch = None;
        for event in world.with(Vec::new(), |w| w.take_fired_events()) {
            map_epoch += 1;
            trace.added.extend(event.circles.iter().copied());
            if map_pub
                .send_copy(sim_hal::hil::map_update(map_epoch, &event.circles))
                .is_err()
            {
                log::warn!("map update {map_epoch} not delivered");
            }
            expect_epoch = Some(map_epoch);
        }
        if let Some(ep) = expect_epoch
            && planner_responsive
        {
            let e = controller::ports::Expectation {
                map_epoch: Some(ep),
                ..Default::default()
            };
            planner_responsive = ports.wait_for(&e, reply_wait);
        }

        lp.cycle(&mut ports);
        // Ground truth at the cycle's read (the world has not moved since).
        observer.after_cycle(&lp, &world.with(sim_hal::Truth::default(), |w| w.truth()));

        if let Some(plan) = &lp.inputs().plan {
            plans_received += 1;
            if !plan.path().is_empty() {
                trace
                    .plans
                    .push(plan.path().iter().map(|p| (p.x, p.y)).collect());
            }
        }
        // Ground truth for the picture, every 0.1 s (outside the cycle).
        if now.is_multiple_of(100_000_000) {
            let t = world.with(sim_hal::Truth::default(), |w| w.truth());
            trace.driven.push((t.x_m, t.y_m));
        }
        if lp.inputs().pong.is_some() {
            planner_responsive = true;
        }
        if let (Some(s), Some(f)) = (sink.as_mut(), lp.frame()) {
            s.wait_for_room();
            s.push(f);
        }
        for e in lp.events().as_slice() {
            log_event(e, &TASK_NAMES);
        }
        lp.clear_events();
        let out = *lp.outputs();
        safe.observe(out.state.safe_state, period_s);
        if out.state.mission_complete != 0 {
            time_to_goal = Some(nanos_to_secs(now));
            break;
        }
        if now >= duration_ns || signals::stop_requested() {
            break;
        }
        if now >= next_progress {
            next_progress += PROGRESS_EVERY_NS;
            let t = world.with(sim_hal::Truth::default(), |w| w.truth());
            log::info!(
                "t={:.0}s at ({:.1}, {:.1}), goal {}",
                nanos_to_secs(now),
                t.x_m,
                t.y_m,
                out.state.goal_index
            );
        }
        let expect = lp.expectation();
        if planner_responsive && !expect.is_empty() && !ports.wait_for(&expect, reply_wait) {
            log::warn!(
                "planner did not answer within {reply_wait:?}: the world goes on without it"
            );
            planner_responsive = false;
        }
        lp.sleep();
    }
    lp.stop_base();
    observer.after_run();
    planner.stop();
    let record_info = finish_record(sink, record)?;
    let t = world.with(sim_hal::Truth::default(), |w| w.truth());
    let facts = RunFacts {
        mode: "sim",
        sim_time_s: nanos_to_secs(t.now_ns),
        wall_time_s: wall.elapsed().as_secs_f64(),
        reached_goal: lp.tasks().mission_complete(),
        goals_reached: lp.outputs().state.goal_index,
        time_to_goal_s: time_to_goal,
        safe_state: safe,
        plans_received,
        planner_restarts: planner.restarts(),
    };
    let truth = FinalTruth {
        x_m: t.x_m,
        y_m: t.y_m,
        collisions: t.collisions,
        min_clearance_m: t.min_clearance_m,
        path_length_m: t.path_length_m,
    };
    let stats = lp.stats().summary(&TASK_NAMES, &config.budgets_ns);
    Ok(MissionReport::new(
        mission,
        facts,
        truth,
        stats,
        record_info,
    ))
}
