//! Hardware in the loop: a `ugv_navigation` mission in real time, with the world in its own
//! process reached over iceoryx2 through the `hal` drive-base trait, as a real base would be;
//! and that world process's `main`.

use std::path::Path;
use std::time::Duration;

use drivers::MonotonicClock;
use hal::Clock;
use hal::clock::{nanos_to_secs, secs_to_nanos};
use hal::wifi::NoWifi;
use ipc::RobotState;
use runtime::assemble::{DeviceFactory, build_graph, unknown_device};
use runtime::hardware::{DRIVE_BASE, DriveBaseEndpoint, WIFI, WifiEndpoint};
use runtime::{BuildContext, ControlLoop, Endpoint, GraphError, PortBinder, rt};
use settings::graph::DeviceSpec;
use settings::mission::MissionKind;
use sim_hal::hil::{HilBase, HilTruthReader, wait_for_world};

use crate::children::{ChildProcess, start_planner};
use crate::driver::{Flow, Hooks, Loop, Pacing, Waiter, drive};
use crate::error::MissionError;
use crate::kinds::ugv::{MissionFiles, UgvSlots, kind_name};
use crate::report::{FinalTruth, MissionReport, RunFacts, SafeStateLog};

/// Odometry older than this reads stale, unless the base's `config.max_age_s` says otherwise
/// (the state estimator's timeout in `ugv.toml`).
const DEFAULT_MAX_AGE_S: f64 = 0.2;

/// The devices of a UGV whose world runs in another process: the base over iceoryx2; no WiFi
/// (the remote world carries no radio yet).
struct HilDevices {
    base: Option<HilBase>,
}

impl DeviceFactory for HilDevices {
    fn device(
        &mut self,
        spec: &DeviceSpec,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        match spec.kind.as_str() {
            DRIVE_BASE => match self.base.take() {
                Some(b) => DriveBaseEndpoint::bind(b, ports),
                None => Err(GraphError {
                    key: format!("graph.devices.{}.kind", spec.name),
                    reason: "a second drive base: the world process has one".into(),
                }),
            },
            WIFI => WifiEndpoint::bind(NoWifi, ports),
            _ => Err(unknown_device(
                spec,
                "hardware-in-the-loop",
                &[DRIVE_BASE, WIFI],
            )),
        }
    }
}

struct HilHooks {
    slots: UgvSlots,
    period_s: f64,
    t0: u64,
    safe: SafeStateLog,
    plans_received: u64,
    time_to_goal_s: Option<f64>,
    last_state: RobotState,
}

impl Hooks<MonotonicClock> for HilHooks {
    fn after_cycle(&mut self, lp: &mut Loop<MonotonicClock>, _: &mut Waiter) -> Flow {
        if lp.read(self.slots.plan).is_some_and(|p| p.is_some()) {
            self.plans_received += 1;
        }
        let state = lp
            .read(self.slots.state)
            .and_then(|s| *s)
            .unwrap_or(self.last_state);
        self.last_state = state;
        self.safe.observe(state.safe_state, self.period_s);
        if state.mission_complete != 0 {
            let now = lp.clock().now().saturating_sub(self.t0);
            self.time_to_goal_s = Some(nanos_to_secs(now));
            return Flow::Stop;
        }
        Flow::Continue
    }
}

/// Runs the mission at `mission_path` in real time; true when it succeeded.
pub fn run(mission_path: &Path, json: bool, record: Option<&Path>) -> Result<bool, MissionError> {
    crate::signals::install();
    let files = MissionFiles::load(mission_path)?;
    if files.mission.kind != MissionKind::UgvNavigation {
        return Err(MissionError::Usage(format!(
            "{}: hardware in the loop runs ugv_navigation missions; this one is of kind {}",
            mission_path.display(),
            kind_name(files.mission.kind)
        )));
    }
    let mut rec = crate::recording::create(record, &files.mission)?;
    let setup = files.ipc(crate::paths::run_namespace());
    let node = ipc::open_node(
        &format!("controller-{}", std::process::id()),
        setup.config.as_deref(),
    )?;
    let max_age_s = files
        .robot
        .graph
        .devices
        .iter()
        .find(|d| d.kind == DRIVE_BASE)
        .and_then(|d| d.config.get("max_age_s"))
        .and_then(toml::Value::as_float)
        .unwrap_or(DEFAULT_MAX_AGE_S);
    let mut base = HilBase::connect(
        &node,
        setup.config.as_deref(),
        &setup.namespace,
        &setup.robot,
        secs_to_nanos(max_age_s),
    )?;
    let mut truth = HilTruthReader::connect(&node, &setup.namespace, &setup.robot)?;
    let mut world = ChildProcess::spawn("world", mission_path, &setup.namespace)?;
    if !wait_for_world(&mut base, &MonotonicClock, Duration::from_secs(20)) {
        return Err(MissionError::Runtime(
            "the world process sent no odometry within 20 s".into(),
        ));
    }
    let mut planner = start_planner(
        "planner",
        mission_path,
        &setup,
        &[],
        &ipc::catalogue::PLANNER_PING,
        &ipc::catalogue::PLANNER_PONG,
    )?;
    let ctx = BuildContext {
        robot: &files.robot,
        mission: Some(&files.mission),
        goals: &files.mission.goals,
        period_ns: files.robot.period_ns(),
    };
    let graph = build_graph(
        &files.robot.graph,
        &ctx,
        &mut HilDevices { base: Some(base) },
        &setup,
    )
    .map_err(|e| MissionError::graph(&files.robot_path, e))?;
    let rt_report = rt::apply(&files.robot.realtime);
    let mut lp = ControlLoop::new(MonotonicClock, graph, true)
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    lp.activate()
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    if let Some(r) = rec.as_mut() {
        r.attach(&mut lp, "hil", &files.robot.name)?;
    }
    let t0 = lp.clock().now();
    let mut hooks = HilHooks {
        slots: UgvSlots::find(&lp, &files)?,
        period_s: nanos_to_secs(files.robot.period_ns()),
        t0,
        safe: SafeStateLog::default(),
        plans_received: 0,
        time_to_goal_s: None,
        last_state: RobotState::default(),
    };
    let mut waiter = Waiter::new(Pacing::RealTime);
    let outcome = drive(
        &mut lp,
        &mut hooks,
        &mut waiter,
        t0,
        t0.saturating_add(secs_to_nanos(files.mission.duration_s)),
        crate::signals::stop_flag(),
    )?;
    let stats = lp.summary();
    let sink = lp.shut_down();
    drop(rt_report.guard);
    // Let the world report its last truth before it stops.
    std::thread::sleep(Duration::from_millis(100));
    let t = truth.latest().unwrap_or_default();
    planner.stop();
    world.stop();
    let record_info = match rec {
        Some(mut r) => {
            r.detach(sink);
            Some(r.finish()?)
        }
        None => None,
    };
    let state = hooks.last_state;
    let facts = RunFacts {
        mode: "hil",
        sim_time_s: nanos_to_secs(outcome.last_cycle_ns.saturating_sub(t0)),
        wall_time_s: outcome.wall_time_s,
        reached_goal: state.mission_complete != 0,
        goals_reached: state.goal_index,
        time_to_goal_s: hooks.time_to_goal_s,
        safe_state: hooks.safe.clone(),
        plans_received: hooks.plans_received,
        planner_restarts: 0,
        interrupted: outcome.interrupted,
    };
    let truth = FinalTruth {
        x_m: t.pose.x,
        y_m: t.pose.y,
        collisions: t.collisions,
        min_clearance_m: t.min_clearance_m,
        path_length_m: t.path_length_m,
    };
    let report = MissionReport::new(&files.mission, facts, truth, stats, record_info);
    report.print(json);
    Ok(report.success)
}

/// `onboard world`: the simulated world in real time until SIGTERM.
pub fn world_main(mission_path: &Path, ns: &str) -> Result<bool, MissionError> {
    crate::signals::install();
    let (mission, robot) = settings::load_mission(mission_path)?;
    let cfg = crate::paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(&format!("world-{}", std::process::id()), cfg.as_deref())?;
    let world = sim_hal::UgvWorld::new(&mission, &robot);
    sim_hal::hil::run_world(
        world,
        MonotonicClock,
        &node,
        ns,
        &robot.name,
        crate::signals::stop_flag(),
    )?;
    Ok(true)
}
