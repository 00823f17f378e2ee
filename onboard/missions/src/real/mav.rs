//! `onboard run MAV.toml --mission PICK.toml`: the picking MAV on its real devices. The graph
//! is the simulated mission's (`mav_pick` and its endpoints), on the same drivers: MAVLink 2 to
//! the autopilot (`devices.mavlink`), the EPM board over its serial line (`devices.epm`), the
//! down camera over V4L2 through its capture thread (`devices.camera`). One pick is flown: the
//! mission's trials, seeds, wind and platform motion belong to the simulator and are not used
//! (its platform height is: the object lies on it).
//!
//! The run ends when the pick task reports done or failed, after `--seconds`, or on SIGINT or
//! SIGTERM. Done: the MAV is told to land and the run waits for it to disarm. Failed or
//! stopped: every device to its safe state, the MAV holding position, until its autopilot
//! reports hold (or land, if its own failsafe chose that).

use std::path::Path;
use std::time::Duration;

use drivers::MonotonicClock;
use drivers::camera::{FrameSource, ThreadedCamera, V4l2Config, V4l2Source};
use drivers::epm::{EpmLink, EpmLinkConfig, SerialPort};
use drivers::mav::{MavLink, MavStats};
use hal::epm::EpmStatus;
use hal::mav::{Mav, MavMode};
use hal::{Clock, Device, Nanos, Reading};
use runtime::assemble::{DeviceFactory, build_graph, unknown_device};
use runtime::hardware::{EPM, EpmEndpoint, MAV, MavEndpoint};
use runtime::ipc_ports::IpcSetup;
use runtime::{ControlLoop, Endpoint, GraphError, PortBinder, SlotRef, rt};
use serde::Serialize;
use settings::RobotConfig;
use settings::graph::DeviceSpec;
use tasks::mav::camera::{DOWN_CAMERA, DownCameraEndpoint};
use tasks::mav::{PickPhase, PickStatus, Sightings};
use vision::detect::{Detector, DetectorConfig};

use super::RunOptions;
use crate::driver::{Flow, Hooks, Loop, Waiter};
use crate::error::MissionError;

/// How long a landing may take before the run gives up waiting (our choice: from the operation
/// height of 1.5 m at PX4's default 0.7 m/s landing speed, 2 s, plus the land detector's 2 s;
/// 60 s covers a landing from any height the mission allows).
const LAND_TIMEOUT: Duration = Duration::from_secs(60);

/// How long the autopilot may take to show hold after the safe state (our choice: an ACK and a
/// HEARTBEAT, 1 s at most on a healthy link).
const HOLD_TIMEOUT: Duration = Duration::from_secs(3);

/// The down camera of a real MAV: V4L2 in the field, any frame source in a bench test.
pub type RealCamera = ThreadedCamera<Box<dyn FrameSource>>;

/// The devices a real MAV flies with.
pub struct MavHardware {
    /// The autopilot.
    pub mav: Option<MavLink>,
    /// The EPM board.
    pub epm: Option<EpmLink<SerialPort>>,
    /// The down camera.
    pub camera: Option<RealCamera>,
}

fn refuse(path: &Path, key: &str, reason: impl Into<String>) -> MissionError {
    MissionError::Config(settings::ConfigError::Invalid {
        path: path.to_path_buf(),
        key: key.into(),
        reason: reason.into(),
    })
}

impl MavHardware {
    /// Opens every device the robot file configures; the first that fails is named.
    pub fn open(robot_path: &Path, robot: &RobotConfig) -> Result<Self, MissionError> {
        let d = &robot.devices;
        let device_error = |key: &str, e: String| {
            MissionError::Runtime(format!("{}: {key}: {e}", robot_path.display()))
        };
        let mav = match &d.mavlink {
            Some(m) => Some(
                // Its error names its key (`devices.mavlink.connection: ...`).
                MavLink::from_settings(m)
                    .map_err(|e| MissionError::Runtime(format!("{}: {e}", robot_path.display())))?,
            ),
            None => None,
        };
        let epm = match &d.epm {
            Some(e) => {
                let port = SerialPort::open(&e.port, e.baud)
                    .map_err(|err| device_error("devices.epm", err.to_string()))?;
                Some(EpmLink::new(port, EpmLinkConfig::default()))
            }
            None => None,
        };
        let camera = match (&d.camera, &robot.camera) {
            (Some(c), Some(cal)) => {
                let source = V4l2Source::open(&V4l2Config {
                    device: c.device.clone(),
                    width: cal.intrinsics.width,
                    height: cal.intrinsics.height,
                    rate_hz: cal.rate_hz,
                })
                .map_err(|e| device_error("devices.camera", e.to_string()))?;
                let source: Box<dyn FrameSource> = Box::new(source);
                Some(ThreadedCamera::new("camera", source))
            }
            (Some(_), None) => {
                return Err(refuse(
                    robot_path,
                    "camera",
                    "devices.camera needs the [camera] section: its size, calibration and detector",
                ));
            }
            (None, _) => None,
        };
        Ok(Self { mav, epm, camera })
    }
}

struct Factory<'a> {
    hw: MavHardware,
    robot: &'a RobotConfig,
}

impl DeviceFactory for Factory<'_> {
    fn device(
        &mut self,
        spec: &DeviceSpec,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        let missing = |key: &str| GraphError {
            key: format!("graph.devices.{}", spec.name),
            reason: format!("needs {key} in the robot file (or a second one: the MAV has one)"),
        };
        match spec.kind.as_str() {
            MAV => MavEndpoint::bind(
                self.hw
                    .mav
                    .take()
                    .ok_or_else(|| missing("devices.mavlink"))?,
                ports,
            ),
            EPM => EpmEndpoint::bind(
                self.hw.epm.take().ok_or_else(|| missing("devices.epm"))?,
                ports,
            ),
            DOWN_CAMERA => {
                let camera = self
                    .hw
                    .camera
                    .take()
                    .ok_or_else(|| missing("devices.camera"))?;
                let cal = self
                    .robot
                    .camera
                    .as_ref()
                    .ok_or_else(|| missing("[camera]"))?;
                let dc: DetectorConfig =
                    settings::table_into(cal.detector.clone()).map_err(|(k, r)| GraphError {
                        key: format!("camera.detector.{}", k.unwrap_or_default()),
                        reason: r,
                    })?;
                let det = Detector::new(&dc, &cal.intrinsics).map_err(|e| GraphError {
                    key: "camera.detector".into(),
                    reason: e.to_string(),
                })?;
                let len = camera.info().len();
                DownCameraEndpoint::bind(camera, det, len, ports)
            }
            _ => Err(unknown_device(spec, "real MAV", &[MAV, EPM, DOWN_CAMERA])),
        }
    }
}

/// Follows the pick; stops the run when it is done or has failed.
struct PickHooks {
    status: Option<SlotRef<PickStatus>>,
    epm: Option<SlotRef<Reading<EpmStatus>>>,
    sightings: Option<SlotRef<Sightings>>,
    last: PickStatus,
    energy_j: f64,
    last_frame: u32,
    frames: u32,
    frames_with_object: u32,
}

impl Hooks<MonotonicClock> for PickHooks {
    fn after_cycle(&mut self, lp: &mut Loop<MonotonicClock>, _: &mut Waiter) -> Flow {
        if let Some(s) = self.status {
            self.last = lp.read(s).map_or(self.last, |s| *s);
        }
        if let Some(s) = self.sightings.and_then(|s| lp.read(s))
            && s.frame != self.last_frame
        {
            self.last_frame = s.frame;
            self.frames += 1;
            self.frames_with_object += u32::from(s.count > 0);
        }
        if let Some(e) = self.epm.and_then(|e| lp.read(e)) {
            self.energy_j = f64::from(e.value.energy_used_j);
        }
        if matches!(self.last.phase, PickPhase::Done | PickPhase::Failed) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }

    fn progress(&self, _: &Loop<MonotonicClock>) -> Option<String> {
        Some(format!(
            "phase {:?}, attempts {}, frames {} ({} with an object)",
            self.last.phase, self.last.pick_attempts, self.frames, self.frames_with_object
        ))
    }
}

/// What a MAV run reports at the end.
#[derive(Debug, Clone, Serialize)]
pub struct MavRunReport {
    /// The robot.
    pub robot: String,
    /// Cycles run.
    pub cycles: u64,
    /// How long the loop ran, s (wall time; the landing after it not included).
    pub duration_s: f64,
    /// Ended by SIGINT or SIGTERM.
    pub interrupted: bool,
    /// The pick's last phase.
    pub phase: PickPhase,
    /// The pick task reported the object delivered.
    pub delivered: bool,
    /// Pick-ups tried.
    pub pick_attempts: u32,
    /// Times the object was lost in flight.
    pub losses: u32,
    /// Times sight was lost during the approach.
    pub sight_losses: u32,
    /// Pulse energy the board accounted, J.
    pub pulse_energy_j: f64,
    /// Camera frames the detector processed.
    pub frames: u32,
    /// Of them, frames with an object.
    pub frames_with_object: u32,
    /// The autopilot's last mode.
    pub final_mode: MavMode,
    /// The MAV was armed at the end.
    pub armed_at_end: bool,
    /// The end was as asked: landed and disarmed after a delivery, holding (or landing)
    /// otherwise.
    pub safe_state_confirmed: bool,
    /// The run was stopped by `--seconds`.
    pub timed_out: bool,
    /// The MAVLink driver's counts.
    pub mavlink: MavStatsReport,
    /// Real-time options applied.
    pub realtime_applied: Vec<String>,
    /// Options the OS refused.
    pub realtime_refused: Vec<String>,
    /// Most allocations in one cycle.
    pub alloc_per_cycle_max: u64,
}

impl MavRunReport {
    /// Delivered, or stopped by a signal or `--seconds`, with the MAV confirmed safe. A failed
    /// pick is not as asked.
    pub fn ended_as_asked(&self) -> bool {
        self.safe_state_confirmed && (self.delivered || self.interrupted || self.timed_out)
    }
}

/// [`MavStats`] for the report.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MavStatsReport {
    /// SET_POSITION_TARGET_LOCAL_NED sent.
    pub setpoints_sent: u32,
    /// The autopilot's heartbeats received.
    pub heartbeats_received: u32,
    /// Times the heartbeat was lost.
    pub heartbeat_losses: u32,
    /// Times the MAV left offboard while engaged.
    pub left_offboard: u32,
    /// Bytes that were not MAVLink.
    pub garbage_bytes: u32,
    /// Frames dropped (CRC, flags, signature, unknown ids, undecodable).
    pub dropped_frames: u32,
    /// Commands that failed.
    pub commands_failed: u32,
}

impl From<MavStats> for MavStatsReport {
    fn from(s: MavStats) -> Self {
        Self {
            setpoints_sent: s.setpoints_sent,
            heartbeats_received: s.heartbeats_received,
            heartbeat_losses: s.heartbeat_losses,
            left_offboard: s.left_offboard,
            garbage_bytes: s.rx.garbage_bytes,
            dropped_frames: s.rx.dropped_frames(),
            commands_failed: s.commands_failed,
        }
    }
}

/// Cycles the link alone (the loop has stopped) until `done` holds for its state or `timeout`;
/// whether it held.
fn settle(
    mav: &mut MavLink,
    period_ns: Nanos,
    timeout: Duration,
    done: impl Fn(&hal::mav::MavState) -> bool,
) -> bool {
    let mut clock = MonotonicClock;
    let t0 = clock.now();
    let mut next = t0;
    while clock.now().saturating_sub(t0) < timeout.as_nanos() as Nanos {
        next += period_ns;
        clock.sleep_until(next);
        let r = mav.read_state(clock.now());
        if r.is_fresh() && done(&r.value) {
            return true;
        }
    }
    false
}

/// The mission of `--mission`: it must be there and have a `[mav_pick]` section.
fn pick_mission(
    robot_path: &Path,
    opts: &RunOptions,
) -> Result<settings::MissionConfig, MissionError> {
    let mission_path = opts.mission.as_deref().ok_or_else(|| {
        MissionError::Usage(format!(
            "{}: a MAV flies a mission: give --mission M.toml (its [mav_pick] section, and its first goal as the drop zone)",
            robot_path.display()
        ))
    })?;
    let mission = settings::load_mission(mission_path)?.0;
    if mission.mav_pick.is_none() {
        return Err(refuse(
            mission_path,
            "mav_pick",
            "the MAV's graph flies a mav_pick mission; this mission has no [mav_pick] section",
        ));
    }
    Ok(mission)
}

/// Flies the mission with `hw` and reports; [`MavRunReport::ended_as_asked`] says whether it
/// ended as asked with every device safe.
pub fn fly(
    robot_path: &Path,
    robot: &RobotConfig,
    opts: &RunOptions,
    hw: MavHardware,
) -> Result<MavRunReport, MissionError> {
    crate::signals::install();
    let mission = pick_mission(robot_path, opts)?;
    let setup = IpcSetup {
        config: crate::paths::iceoryx2_config(robot_path),
        namespace: opts.ns.clone().unwrap_or_else(|| "onboard".into()),
        robot: robot.name.clone(),
    };
    let rt_report = rt::apply(&robot.realtime);
    for r in &rt_report.refused {
        log::warn!("realtime: {r}");
    }
    let ctx = runtime::BuildContext {
        robot,
        mission: Some(&mission),
        goals: &mission.goals,
        period_ns: robot.period_ns(),
    };
    let graph = build_graph(&robot.graph, &ctx, &mut Factory { hw, robot }, &setup)
        .map_err(|e| MissionError::graph(robot_path, e))?;
    let mut lp = ControlLoop::new(MonotonicClock, graph, true)
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    lp.activate()
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    let status = lp.slot::<PickStatus>("pick.status").ok();
    let mut hooks = PickHooks {
        status,
        epm: lp.slot("gripper.status").ok(),
        sightings: lp.slot("camera.sightings").ok(),
        last: PickStatus::default(),
        energy_j: 0.0,
        last_frame: 0,
        frames: 0,
        frames_with_object: 0,
    };
    if status.is_none() {
        log::warn!("no task `pick` in the graph: the run ends on a signal or --seconds only");
    }
    let t0 = lp.clock().now();
    let outcome = super::drive_real_time(&mut lp, &mut hooks, opts)?;
    let duration_s = hal::clock::nanos_to_secs(lp.clock().now().saturating_sub(t0));
    let stats = lp.summary();
    let delivered = hooks.last.phase == PickPhase::Done;
    let mav_name = robot
        .graph
        .devices
        .iter()
        .find(|d| d.kind == MAV)
        .map(|d| d.name.clone())
        .unwrap_or_default();
    let period = robot.period_ns();
    let (confirmed, final_state, mav_stats) = match lp.endpoint::<MavEndpoint<MavLink>>(&mav_name) {
        Some(e) => {
            let m = e.device_mut();
            let now = MonotonicClock.now();
            let confirmed = if delivered {
                log::info!("delivered: landing");
                m.land(now);
                settle(m, period, LAND_TIMEOUT, |s| !s.armed)
            } else {
                log::info!("stopping: the MAV holds position");
                let _ = m.safe_state(now);
                settle(m, period, HOLD_TIMEOUT, |s| {
                    matches!(s.mode, MavMode::Hold | MavMode::Land) || !s.armed
                })
            };
            let s = m.read_state(MonotonicClock.now()).value;
            (confirmed, Some(s), Some(m.stats()))
        }
        None => (false, None, None),
    };
    let _ = lp.shut_down();
    drop(rt_report.guard);
    let report = MavRunReport {
        robot: robot.name.clone(),
        cycles: outcome.cycles,
        duration_s,
        interrupted: outcome.interrupted,
        phase: hooks.last.phase,
        delivered,
        pick_attempts: hooks.last.pick_attempts,
        losses: hooks.last.losses,
        sight_losses: hooks.last.sight_losses,
        pulse_energy_j: hooks.energy_j,
        frames: hooks.frames,
        frames_with_object: hooks.frames_with_object,
        final_mode: final_state.map_or(MavMode::default(), |s| s.mode),
        armed_at_end: final_state.is_some_and(|s| s.armed),
        safe_state_confirmed: confirmed,
        timed_out: !delivered && !outcome.interrupted && hooks.last.phase != PickPhase::Failed,
        mavlink: mav_stats.unwrap_or_default().into(),
        realtime_applied: rt_report.applied.clone(),
        realtime_refused: rt_report.refused.clone(),
        alloc_per_cycle_max: stats.alloc_per_cycle_max,
    };
    eprintln!(
        "run {}: {} cycles, pick {:?} after {} attempts, {} frames, MAV {:?}{}, safe state {}",
        report.robot,
        report.cycles,
        report.phase,
        report.pick_attempts,
        report.frames,
        report.final_mode,
        if report.armed_at_end {
            " armed"
        } else {
            " disarmed"
        },
        if confirmed {
            "confirmed"
        } else {
            "NOT confirmed"
        }
    );
    if opts.json {
        match serde_json::to_string(&report) {
            Ok(s) => println!("{s}"),
            Err(e) => eprintln!("error: report not serialisable: {e}"),
        }
    }
    Ok(report)
}

/// `onboard run` for a MAV: opens the robot file's devices and flies.
pub fn run(
    robot_path: &Path,
    robot: &RobotConfig,
    opts: &RunOptions,
) -> Result<bool, MissionError> {
    // A bad mission is refused before any device is opened.
    pick_mission(robot_path, opts)?;
    let hw = MavHardware::open(robot_path, robot)?;
    Ok(fly(robot_path, robot, opts, hw)?.ended_as_asked())
}
