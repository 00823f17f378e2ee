//! Hardware in the loop: a `ugv_navigation` mission in real time, with the world in its own
//! process reached over iceoryx2 through the `hal` drive-base trait, as a real base would be;
//! and that world process's `main`.

use std::path::Path;
use std::time::Duration;

use drivers::MonotonicClock;
use hal::Clock;
use hal::clock::{nanos_to_secs, secs_to_nanos};
use hal::wifi::NoWifi;
use ipc::HilTruth;
use runtime::assemble::{DeviceFactory, build_graph, unknown_device};
use runtime::hardware::{DRIVE_BASE, DriveBaseEndpoint, WIFI, WifiEndpoint};
use runtime::{BuildContext, ControlLoop, Endpoint, GraphError, PortBinder, rt};
use settings::graph::DeviceSpec;
use settings::mission::MissionKind;
use sim_hal::hil::{HilBase, HilTruthReader, wait_for_world};

use crate::children::ChildProcess;
use crate::driver::{Flow, Hooks, Loop, Pacing, Waiter, drive};
use crate::error::MissionError;
use crate::kinds::ugv::{MissionFiles, UgvProgress, kind_name, start_astar};
use crate::report::{FinalTruth, MissionReport, WorldLoss};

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

/// Ground truth older than this (mission time) means the world process stopped answering.
const TRUTH_TIMEOUT_S: f64 = 1.0;

struct HilHooks {
    progress: UgvProgress,
    t0: u64,
    world: ChildProcess,
    truth: HilTruthReader,
    /// The newest ground truth, with its mission time.
    last_truth: Option<(HilTruth, f64)>,
    world_lost: Option<WorldLoss>,
}

impl HilHooks {
    /// Takes the world's newest truth and checks that the world is still there.
    fn watch_world(&mut self, t_s: f64) -> bool {
        if let Some(t) = self.truth.latest()
            && self
                .last_truth
                .is_none_or(|(l, _)| l.stamp_ns != t.stamp_ns)
        {
            self.last_truth = Some((t, t_s));
        }
        let silent_for = t_s - self.last_truth.map_or(0.0, |(_, at)| at);
        let reason = if let Some(e) = self.world.failure() {
            e.to_string()
        } else if silent_for > TRUTH_TIMEOUT_S {
            format!("no ground truth from the world process for {silent_for:.1} s")
        } else {
            return true;
        };
        log::error!("t={t_s:.3}s world lost: {reason}");
        self.world_lost = Some(WorldLoss {
            at_s: t_s,
            reason,
            last_truth_s: self.last_truth.map(|(_, at)| at),
        });
        false
    }
}

impl Hooks<MonotonicClock> for HilHooks {
    fn after_cycle(&mut self, lp: &mut Loop<MonotonicClock>, _: &mut Waiter) -> Flow {
        let t_s = nanos_to_secs(lp.clock().now().saturating_sub(self.t0));
        if !self.watch_world(t_s) || self.progress.observe(lp, t_s) {
            Flow::Stop
        } else {
            Flow::Continue
        }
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
    let truth = HilTruthReader::connect(&node, &setup.namespace, &setup.robot)?;
    let mut world = ChildProcess::spawn("world", mission_path, &setup.namespace)?;
    let waited = std::time::Instant::now();
    while !wait_for_world(&mut base, &MonotonicClock, Duration::from_millis(100)) {
        if let Some(e) = world.failure() {
            return Err(e);
        }
        if waited.elapsed() > Duration::from_secs(20) {
            return Err(MissionError::Runtime(
                "the world process sent no odometry within 20 s".into(),
            ));
        }
    }
    let mut planner = start_astar(&files, &setup)?;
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
        progress: UgvProgress::new(&lp, &files)?,
        t0,
        world,
        truth,
        last_truth: None,
        world_lost: None,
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
    if hooks.world_lost.is_none() {
        std::thread::sleep(Duration::from_millis(100));
        let t_s = nanos_to_secs(MonotonicClock.now().saturating_sub(t0));
        hooks.watch_world(t_s);
    }
    planner.stop();
    hooks.world.stop();
    let record_info = match rec {
        Some(mut r) => {
            r.detach(sink);
            Some(r.finish()?)
        }
        None => None,
    };
    let mut facts = hooks.progress.facts(
        "hil",
        nanos_to_secs(outcome.last_cycle_ns.saturating_sub(t0)),
        &outcome,
        0,
    );
    // Only what the world reported: nothing when it never did.
    let truth = hooks.last_truth.map(|(t, _)| FinalTruth {
        x_m: t.pose.x,
        y_m: t.pose.y,
        collisions: t.collisions,
        min_clearance_m: t.min_clearance_m,
        path_length_m: t.path_length_m,
    });
    facts.world_lost = hooks.world_lost.clone();
    let report = MissionReport::new(&files.mission, facts, truth, stats, record_info);
    report.print(json);
    Ok(report.success)
}

/// `onboard world`: the simulated world in real time until SIGTERM.
pub fn world_main(mission_path: &Path, ns: &str) -> Result<bool, MissionError> {
    crate::signals::install();
    crate::children::watch_parent();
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
