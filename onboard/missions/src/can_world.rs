//! `onboard can-world ROBOT.toml --ns NS`: the robot's simulated CAN bus and track drives in
//! real time in their own process, bridged over iceoryx2 (`sim_hal::can::hil`), so that
//! `onboard run` with `devices.canopen.transport = "hil"` drives them through the production
//! path. On SIGTERM it reports each drive's end state: CiA 402 state, sprocket travel, speed.

use std::path::Path;

use drivers::MonotonicClock;
use serde::Serialize;
use sim_hal::can::SimDrive;

use crate::error::MissionError;

/// One drive at the end.
#[derive(Debug, Clone, Serialize)]
pub struct DriveEnd {
    /// CiA 402 state.
    pub state: String,
    /// Sprocket angle travelled since start-up, rad (ground truth).
    pub sprocket_rad: f64,
    /// Sprocket speed at the end, rad/s.
    pub sprocket_radps: f64,
}

/// The world's end report.
#[derive(Debug, Clone, Serialize)]
pub struct CanWorldReport {
    /// Left and right.
    pub drives: Vec<DriveEnd>,
    /// Frames delivered on the bus.
    pub frames: u64,
}

/// Runs the bus of `robot_path` until SIGTERM.
pub fn run(robot_path: &Path, ns: &str, json: bool) -> Result<bool, MissionError> {
    crate::signals::install();
    let robot = settings::load_robot(robot_path)?;
    let (net, nodes) = sim_hal::tracks::build_network(&robot, 0).ok_or_else(|| {
        MissionError::Config(settings::ConfigError::Invalid {
            path: robot_path.to_path_buf(),
            key: "devices.canopen".into(),
            reason: "the simulated CAN world needs the robot's CANopen tracks".into(),
        })
    })?;
    let cfg = crate::paths::iceoryx2_config(robot_path);
    let node = ipc::open_node(&format!("can-world-{}", std::process::id()), cfg.as_deref())?;
    let net = sim_hal::can::SharedCanNetwork::new(net);
    sim_hal::can::hil::run_can_world(
        net.clone(),
        MonotonicClock,
        &node,
        ns,
        &robot.name,
        crate::signals::stop_flag(),
    )?;
    let gear = robot
        .devices
        .canopen
        .as_ref()
        .map_or(1.0, |c| c.tracks.gear_ratio);
    let drives = nodes
        .iter()
        .map(|&n| {
            net.with(None, |w| {
                w.device_mut::<SimDrive>(n).map(|d| DriveEnd {
                    state: format!("{:?}", d.state()),
                    sprocket_rad: d.output_rad(),
                    sprocket_radps: d.motor().omega_radps / gear,
                })
            })
        })
        .collect::<Option<Vec<_>>>()
        .unwrap_or_default();
    let report = CanWorldReport {
        drives,
        frames: net.with(0, |w| w.bus.stats().counters.frames),
    };
    eprintln!("can world: {report:?}");
    if json {
        match serde_json::to_string(&report) {
            Ok(s) => println!("{s}"),
            Err(e) => eprintln!("error: report not serialisable: {e}"),
        }
    }
    Ok(true)
}
