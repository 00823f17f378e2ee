//! `onboard run`: the real hardware. Refuses clearly, naming the device, while a device the robot
//! needs has no real driver yet.

use std::path::Path;

use settings::robot::{Backend, RobotKind};

use crate::error::MissionError;

/// Checks the robot file against the drivers that exist and starts what can start.
pub fn run(robot_path: &Path) -> Result<bool, MissionError> {
    let robot = settings::load_robot(robot_path)?;
    if robot.backend != Backend::Real {
        return Err(MissionError::Usage(format!(
            "{}: backend = \"sim\"; `onboard run` drives real hardware (use `onboard sim MISSION.toml` for the simulator)",
            robot_path.display()
        )));
    }
    let missing = missing_drivers(&robot);
    if let Some(first) = missing.first() {
        return Err(MissionError::Usage(format!(
            "{}: {first}",
            robot_path.display()
        )));
    }
    // Every device has a driver: open what exists so a wrong interface name is reported now.
    if let Some(can) = &robot.devices.can {
        drivers::can::open(can).map_err(|e| MissionError::Usage(e.to_string()))?;
    }
    Err(MissionError::Usage(format!(
        "{}: no real drive base driver exists yet, so the UGV task set cannot run",
        robot_path.display()
    )))
}

/// One line per device the robot needs that has no real driver.
pub fn missing_drivers(robot: &settings::RobotConfig) -> Vec<String> {
    let mut out = Vec::new();
    let d = &robot.devices;
    let need = |key: &str, name: Option<&String>, out: &mut Vec<String>| {
        let role = drivers::registry::role(key);
        let what = role.map_or(key, |r| r.what);
        match name {
            None => out.push(format!(
                "devices.{key}: the robot has no {what} configured, and the UGV task set needs one"
            )),
            Some(n) if !role.is_some_and(|r| r.drivers.contains(&n.as_str())) => {
                let known = role.map(|r| r.drivers.join(", ")).unwrap_or_default();
                out.push(format!(
                    "devices.{key} = {n:?}: no real driver for the {what} yet{}",
                    if known.is_empty() {
                        String::new()
                    } else {
                        format!(" (available: {known})")
                    }
                ))
            }
            Some(_) => {}
        }
    };
    if robot.kind == RobotKind::Ugv {
        need("drive_base", d.drive_base.as_ref(), &mut out);
    }
    if !d.wifi.is_empty() {
        let source = d.wifi_reader.source.as_str().to_string();
        need("wifi", Some(&source), &mut out);
    }
    if let Some(a) = &d.arm {
        need("arm", Some(a), &mut out);
    }
    if let Some(f) = &d.force_sensor {
        need("force_sensor", Some(f), &mut out);
    }
    out
}
