//! `onboard hil`: the mission in real time, with the world in its own process reached over
//! iceoryx2 through the `hal` drive-base trait, as a real base would be.

use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use controller::events::log_event;
use controller::ports::ControllerPorts;
use controller::ugv::{TASK_NAMES, UgvTaskConfig};
use controller::ugv_loop::UgvLoop;
use drivers::MonotonicClock;
use hal::clock::{nanos_to_secs, secs_to_nanos};
use sim_hal::hil::{HilBase, HilTruthReader, wait_for_world};

use crate::child::{ChildProcess, start_planner};
use crate::error::CliError;
use crate::report::{
    FinalTruth, MissionReport, RunFacts, SafeStateLog, create_record, finish_record,
};
use crate::{paths, signals};

/// Runs the mission in real time; exit 0 on success, 1 on failure.
pub fn run(mission_path: &Path, json: bool, record: Option<&Path>) -> Result<ExitCode, CliError> {
    signals::install();
    let (mission, robot) = settings::load_mission(mission_path)?;
    let ns = paths::run_namespace();
    let iox_cfg = paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(
        &format!("controller-{}", std::process::id()),
        iox_cfg.as_deref(),
    )?;
    let mut ports = ControllerPorts::open(&node, iox_cfg.as_deref(), &ns, &robot.name)?;
    let config = UgvTaskConfig::new(&robot, &mission.goals);
    let mut base = HilBase::connect(
        &node,
        iox_cfg.as_deref(),
        &ns,
        &robot.name,
        config.odometry_timeout_ns,
    )?;
    let mut truth = HilTruthReader::connect(&node, &ns, &robot.name)?;
    let mut world = ChildProcess::spawn("world", mission_path, &ns)?;
    if !wait_for_world(&mut base, Duration::from_secs(20)) {
        return Err(CliError::Runtime(
            "the world process sent no odometry within 20 s".into(),
        ));
    }
    let mut planner = start_planner(mission_path, &ns, &mut ports)?;
    let mut sink = create_record(record, &mission, &config)?;
    let rt = controller::rt::apply(&robot.realtime);
    for r in &rt.refused {
        log::warn!("real-time option refused: {r}");
    }
    // The remote world carries no radio yet: the controller runs without WiFi in HIL.
    let mut lp = UgvLoop::new(
        MonotonicClock,
        base,
        hal::wifi::NoWifi,
        &config,
        sink.is_some(),
        true,
    );
    let duration_ns = secs_to_nanos(mission.duration_s);
    let period_s = nanos_to_secs(config.period_ns);
    let mut safe = SafeStateLog::default();
    let mut plans_received = 0;
    let mut time_to_goal = None;
    let wall = Instant::now();
    let t0 = drivers::clock::monotonic_now();
    loop {
        lp.cycle(&mut ports);
        let elapsed = lp.inputs().now_ns.saturating_sub(t0);
        if lp.inputs().plan.is_some() {
            plans_received += 1;
        }
        if let (Some(s), Some(f)) = (sink.as_mut(), lp.frame()) {
            s.push(f);
        }
        for e in lp.events().as_slice() {
            log_event(e, &TASK_NAMES);
        }
        lp.clear_events();
        safe.observe(lp.outputs().state.safe_state, period_s);
        if lp.outputs().state.mission_complete != 0 {
            time_to_goal = Some(nanos_to_secs(elapsed));
            break;
        }
        if elapsed >= duration_ns || signals::stop_requested() {
            break;
        }
        lp.sleep();
    }
    lp.stop_base();
    // Let the world report its last truth before it stops.
    std::thread::sleep(Duration::from_millis(100));
    let t = truth.latest().unwrap_or_default();
    planner.stop();
    world.stop();
    let record_info = finish_record(sink, record)?;
    let facts = RunFacts {
        mode: "hil",
        sim_time_s: nanos_to_secs(lp.inputs().now_ns.saturating_sub(t0)),
        wall_time_s: wall.elapsed().as_secs_f64(),
        reached_goal: lp.tasks().mission_complete(),
        goals_reached: lp.outputs().state.goal_index,
        time_to_goal_s: time_to_goal,
        safe_state: safe,
        plans_received,
        planner_restarts: 0,
    };
    let truth = FinalTruth {
        x_m: t.pose.x,
        y_m: t.pose.y,
        collisions: t.collisions,
        min_clearance_m: t.min_clearance_m,
        path_length_m: t.path_length_m,
    };
    let stats = lp.stats().summary(&TASK_NAMES, &config.budgets_ns);
    let report = MissionReport::new(&mission, facts, truth, stats, record_info);
    report.print(json);
    Ok(crate::error::outcome(report.success))
}
