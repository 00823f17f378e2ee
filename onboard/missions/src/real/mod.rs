//! `onboard run ROBOT.toml`: the robot on its real devices. Opens every configured device,
//! brings the CANopen network up and both track drives to operation enabled, applies the robot
//! file's real-time options, and runs the graph in real time until SIGTERM or SIGINT; then a
//! quick stop, every device to its safe state (the drives' statuswords confirm it), exit 0. A
//! device that cannot be opened or brought up is named on one line and the exit status is 1; a
//! robot file that asks for something this program cannot do is refused with status 2.

pub mod bus;
pub mod check;
pub mod mav;

use std::path::{Path, PathBuf};
use std::time::Duration;

use canopen::cia402::State;
use drivers::MonotonicClock;
use drivers::tracks::{TrackedBase, TrackedBaseConfig};
use hal::base::{DriveBase, Odometry, VelocityCommand};
use hal::wifi::NoWifi;
use hal::{Clock, Device, Nanos};
use runtime::assemble::{DeviceFactory, build_graph, unknown_device};
use runtime::hardware::{DRIVE_BASE, WIFI, WifiEndpoint};
use runtime::ipc_ports::IpcSetup;
use runtime::{BuildContext, ControlLoop, Endpoint, GraphError, PortBinder, rt};
use serde::Serialize;
use settings::canopen::CanTransport;
use settings::graph::DeviceSpec;
use settings::robot::Backend;

use crate::driver::{Flow, Hooks, Loop, Pacing, Waiter, drive};
use crate::error::MissionError;
use crate::tracks_endpoint::TrackedBaseEndpoint;
pub use bus::RealCanBus;
pub use check::missing_drivers;

/// The tracked base on the robot's bus.
pub type RealTrackedBase = TrackedBase<RealCanBus>;

/// The drives must be operation enabled this soon after start-up (our choice: a bring-up takes
/// ~0.2 s on an idle bus; 5 s covers drives that boot slowly after power-on).
const BRING_UP_TIMEOUT_NS: Nanos = 5_000_000_000;

/// How long the quick stop may take to end in switch on disabled on both drives (our choice:
/// from full speed a drive ramps down in ~0.1 s).
const QUICK_STOP_TIMEOUT: Duration = Duration::from_secs(2);

/// What `onboard run` is told besides the robot file.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// A mission file: its goals for the plan client, its map for the planner process.
    pub mission: Option<PathBuf>,
    /// The iceoryx2 namespace (default `onboard`).
    pub ns: Option<String>,
    /// Stop after this long, s (default: run until a signal).
    pub seconds: Option<f64>,
    /// Print the JSON line.
    pub json: bool,
}

/// What a run reports at the end.
#[derive(Debug, Clone, Serialize)]
pub struct RealReport {
    /// The robot.
    pub robot: String,
    /// Cycles run.
    pub cycles: u64,
    /// Ended by SIGINT or SIGTERM.
    pub interrupted: bool,
    /// Cycles to bring both drives to operation enabled.
    pub bring_up_cycles: u64,
    /// Wall time from the command's start to the first control cycle (files, bus, graph, the
    /// drives' bring-up), ms.
    pub start_up_ms: f64,
    /// Both drives ended the quick stop in switch on disabled.
    pub safe_state_confirmed: bool,
    /// Each drive's CiA 402 state at the end.
    pub drive_states: [String; 2],
    /// Distance the odometry integrated, m.
    pub odometry_distance_m: f64,
    /// Real-time options applied and refused.
    pub realtime_applied: Vec<String>,
    /// Options the OS refused.
    pub realtime_refused: Vec<String>,
    /// Most allocations in one cycle.
    pub alloc_per_cycle_max: u64,
    /// Faults the base saw, all names.
    pub faults_total: u32,
}

/// The devices of the real UGV.
struct RealDevices {
    base: Option<RealTrackedBase>,
}

impl DeviceFactory for RealDevices {
    fn device(
        &mut self,
        spec: &DeviceSpec,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        match spec.kind.as_str() {
            DRIVE_BASE => match self.base.take() {
                Some(b) => TrackedBaseEndpoint::bind(b, ports),
                None => Err(GraphError {
                    key: format!("graph.devices.{}.kind", spec.name),
                    reason: "a second drive base: the robot has one".into(),
                }),
            },
            // No adapters configured (`devices.wifi` empty): the radio task sees none.
            WIFI => WifiEndpoint::bind(NoWifi, ports),
            _ => Err(unknown_device(spec, "real", &[DRIVE_BASE, WIFI])),
        }
    }
}

/// Measures the odometry's travel; stops the run after its time.
struct RealHooks {
    odometry: runtime::SlotRef<hal::Reading<Odometry>>,
    last: Option<(f64, f64)>,
    distance_m: f64,
}

impl Hooks<MonotonicClock> for RealHooks {
    fn after_cycle(&mut self, lp: &mut Loop<MonotonicClock>, _: &mut Waiter) -> Flow {
        if let Some(r) = lp.read(self.odometry)
            && r.is_fresh()
        {
            let p = (r.value.x_m, r.value.y_m);
            if let Some(l) = self.last {
                self.distance_m += (p.0 - l.0).hypot(p.1 - l.1);
            }
            self.last = Some(p);
        }
        Flow::Continue
    }

    fn progress(&self, _lp: &Loop<MonotonicClock>) -> Option<String> {
        Some(format!("odometry {:.2} m", self.distance_m))
    }
}

fn refuse(path: &Path, key: &str, reason: impl Into<String>) -> MissionError {
    MissionError::Config(settings::ConfigError::Invalid {
        path: path.to_path_buf(),
        key: key.into(),
        reason: reason.into(),
    })
}

/// Opens the bus the robot file names.
fn open_bus(
    robot_path: &Path,
    robot: &settings::RobotConfig,
    setup: &IpcSetup,
    node: &ipc::IpcNode,
) -> Result<RealCanBus, MissionError> {
    let c = robot.devices.canopen.as_ref().ok_or_else(|| {
        refuse(
            robot_path,
            "devices.canopen",
            "the canopen_tracks base needs it",
        )
    })?;
    match c.transport {
        CanTransport::Socketcan => {
            let iface = robot.devices.can.as_deref().ok_or_else(|| {
                refuse(
                    robot_path,
                    "devices.can",
                    "transport = \"socketcan\" needs the interface",
                )
            })?;
            let bus = drivers::can::open(iface)
                .map_err(|e| MissionError::Runtime(format!("devices.can: {e}")))?;
            log::info!(
                "can: {iface} opened; its bit rate is the interface's (set with `ip link`), the robot file says {} bit/s",
                c.bit_rate
            );
            Ok(RealCanBus::Socket(bus))
        }
        CanTransport::Hil => {
            let bus = sim_hal::can::hil::HilCanBus::connect(
                node,
                setup.config.as_deref(),
                &setup.namespace,
                &setup.robot,
            )
            .map_err(|e| {
                MissionError::Runtime(format!("devices.canopen.transport = \"hil\": {e:?}"))
            })?;
            Ok(RealCanBus::Hil(bus))
        }
    }
}

/// Drives `lp` at its real-time rate from now until `--seconds` have passed (when given) or a
/// stop signal arrives.
fn drive_real_time(
    lp: &mut Loop<MonotonicClock>,
    hooks: &mut impl Hooks<MonotonicClock>,
    opts: &RunOptions,
) -> Result<crate::driver::RunOutcome, MissionError> {
    let t0 = lp.clock().now();
    let until = opts
        .seconds
        .map_or(Nanos::MAX, |s| t0.saturating_add((s * 1e9) as Nanos));
    drive(
        lp,
        hooks,
        &mut Waiter::new(Pacing::RealTime),
        t0,
        until,
        crate::signals::stop_flag(),
    )
}

/// Runs the robot of `robot_path`; true when it ended as asked with every device safe.
pub fn run(robot_path: &Path, opts: &RunOptions) -> Result<bool, MissionError> {
    let started = std::time::Instant::now();
    crate::signals::install();
    let robot = settings::load_robot(robot_path)?;
    if robot.backend != Backend::Real {
        return Err(MissionError::Usage(format!(
            "{}: backend = \"sim\"; `onboard run` drives real hardware (use `onboard sim MISSION.toml` for the simulator)",
            robot_path.display()
        )));
    }
    if let Some(first) = missing_drivers(&robot).first() {
        return Err(MissionError::Usage(format!(
            "{}: {first}",
            robot_path.display()
        )));
    }
    if robot.kind == settings::robot::RobotKind::Mav {
        return mav::run(robot_path, &robot, opts);
    }
    if !robot.devices.wifi.is_empty() {
        return Err(refuse(
            robot_path,
            "devices.wifi",
            "`onboard run` does not drive WiFi adapters yet (the Linux driver runs in `onboard timing`); remove them",
        ));
    }
    let cfg = TrackedBaseConfig::from_robot(&robot).ok_or_else(|| {
        refuse(
            robot_path,
            "devices.canopen",
            "the canopen_tracks base needs it",
        )
    })?;
    let mission = match &opts.mission {
        Some(p) => Some(settings::load_mission(p)?.0),
        None => None,
    };
    let setup = IpcSetup {
        config: crate::paths::iceoryx2_config(robot_path),
        namespace: opts.ns.clone().unwrap_or_else(|| "onboard".into()),
        robot: robot.name.clone(),
    };
    let node = ipc::open_node(
        &format!("onboard-run-{}", std::process::id()),
        setup.config.as_deref(),
    )?;
    let bus = open_bus(robot_path, &robot, &setup, &node)?;
    let start = mission.as_ref().map_or(Odometry::default(), |m| Odometry {
        x_m: m.start.x,
        y_m: m.start.y,
        yaw_rad: m.start.yaw,
        ..Odometry::default()
    });
    let rt_report = rt::apply(&robot.realtime);
    for r in &rt_report.refused {
        log::warn!("realtime: {r}");
    }
    let base = TrackedBase::new(cfg, bus, start);
    let mut planner = match &opts.mission {
        Some(p) => Some(crate::children::start_planner(
            "planner",
            p,
            &setup,
            &[],
            &ipc::catalogue::PLANNER_PING,
            &ipc::catalogue::PLANNER_PONG,
        )?),
        None => None,
    };
    let goals = mission.as_ref().map_or(&[][..], |m| &m.goals[..]);
    let ctx = BuildContext {
        robot: &robot,
        mission: mission.as_ref(),
        goals,
        period_ns: robot.period_ns(),
    };
    let graph = build_graph(
        &robot.graph,
        &ctx,
        &mut RealDevices { base: Some(base) },
        &setup,
    )
    .map_err(|e| MissionError::graph(robot_path, e))?;
    let mut lp = ControlLoop::new(MonotonicClock, graph, true)
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    lp.activate()
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    let base_name = robot
        .graph
        .devices
        .iter()
        .find(|d| d.kind == DRIVE_BASE)
        .map(|d| d.name.clone())
        .unwrap_or_default();
    // Brought up last, so SYNC follows without a pause (drives watch it).
    let bring_up_cycles = lp
        .endpoint::<TrackedBaseEndpoint<RealCanBus>>(&base_name)
        .ok_or_else(|| {
            MissionError::Runtime(format!(
                "{}: no drive base in the graph",
                robot_path.display()
            ))
        })?
        .device_mut()
        .bring_up(&mut MonotonicClock, BRING_UP_TIMEOUT_NS)
        .map_err(|e| {
            MissionError::Runtime(format!("{}: devices.canopen: {e}", robot_path.display()))
        })?;
    // Files read, bus opened, graph built, drives enabled: what a restart costs the robot.
    let start_up_ms = started.elapsed().as_secs_f64() * 1e3;
    log::info!(
        "tracks: both drives operation enabled after {bring_up_cycles} cycles; first cycle \
         {start_up_ms:.0} ms after start"
    );
    let mut hooks = RealHooks {
        odometry: lp
            .slot(&format!("{base_name}.odometry"))
            .map_err(MissionError::Runtime)?,
        last: None,
        distance_m: 0.0,
    };
    let outcome = drive_real_time(&mut lp, &mut hooks, opts)?;
    let stats = lp.summary();
    log::info!("stopping: quick stop, every device to its safe state");
    let (confirmed, states, faults) =
        match lp.endpoint::<TrackedBaseEndpoint<RealCanBus>>(&base_name) {
            Some(e) => quick_stop(e.device_mut()),
            None => (false, Default::default(), 0),
        };
    let _ = lp.shut_down();
    drop(rt_report.guard);
    if let Some(p) = planner.as_mut() {
        p.stop();
    }
    let report = RealReport {
        robot: robot.name.clone(),
        cycles: outcome.cycles,
        interrupted: outcome.interrupted,
        bring_up_cycles,
        start_up_ms,
        safe_state_confirmed: confirmed,
        drive_states: states,
        odometry_distance_m: hooks.distance_m,
        realtime_applied: rt_report.applied.clone(),
        realtime_refused: rt_report.refused.clone(),
        alloc_per_cycle_max: stats.alloc_per_cycle_max,
        faults_total: faults,
    };
    eprintln!(
        "run {}: {} cycles, odometry {:.2} m, safe state {}, drives {} / {}",
        report.robot,
        report.cycles,
        report.odometry_distance_m,
        if confirmed {
            "confirmed"
        } else {
            "NOT confirmed"
        },
        report.drive_states[0],
        report.drive_states[1]
    );
    if opts.json {
        match serde_json::to_string(&report) {
            Ok(s) => println!("{s}"),
            Err(e) => eprintln!("error: report not serialisable: {e}"),
        }
    }
    if !confirmed {
        log::error!("the drives did not confirm their safe state");
    }
    Ok(confirmed)
}

/// Quick stop on both drives, cycled until both end in switch on disabled or the timeout;
/// (confirmed, the drives' states, faults seen).
fn quick_stop(base: &mut RealTrackedBase) -> (bool, [String; 2], u32) {
    let mut clock = MonotonicClock;
    let t0 = clock.now();
    let period = base.config().period_ns;
    let mut next = t0;
    let _ = base.safe_state(t0);
    let mut confirmed = false;
    while clock.now().saturating_sub(t0) < QUICK_STOP_TIMEOUT.as_nanos() as Nanos {
        next += period;
        clock.sleep_until(next);
        let now = clock.now();
        base.read_odometry(now);
        let _ = base.command(VelocityCommand::STOP, now);
        let s = base.drive_status();
        if s.iter().all(|d| d.state == Some(State::SwitchOnDisabled)) {
            confirmed = true;
            break;
        }
    }
    let s = base.drive_status();
    let name = |k: usize| {
        s[k].state
            .map_or("unknown".to_string(), |st| format!("{st:?}"))
    };
    let faults = base.report().faults.iter().sum();
    (confirmed, [name(0), name(1)], faults)
}
