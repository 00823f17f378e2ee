//! Which devices of a robot file have no real driver yet, so `onboard run` refuses clearly,
//! naming the device.

use settings::robot::RobotKind;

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
    if robot.kind == RobotKind::Mav {
        if d.mavlink.is_none() {
            out.push("devices.mavlink: the MAV task set needs its autopilot link".into());
        }
        let has = |kind: &str| robot.graph.devices.iter().any(|g| g.kind == kind);
        if has("epm") && d.epm.is_none() {
            out.push(
                "devices.epm: the graph has an EPM gripper; name its serial port (port = \"/dev/ttyUSB0\")"
                    .into(),
            );
        }
        if has("peer") {
            out.push(
                "graph.devices: a `peer` device (the team link to the carrier) has no real driver yet: the link between robots is Zenoh, not built yet"
                    .into(),
            );
        }
        if has("down_camera") && d.camera.is_none() {
            out.push(
                "devices.camera: the graph has a down camera; name its V4L2 device (device = \"/dev/video0\")"
                    .into(),
            );
        }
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
