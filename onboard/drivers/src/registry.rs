//! Which real drivers exist, so a robot file that names a missing one is refused clearly.

/// A device role of the robot file and the drivers that implement it here.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Role {
    /// The key in the robot file's `[devices]` table.
    pub key: &'static str,
    /// What the device is, for messages.
    pub what: &'static str,
    /// Driver names available for it.
    pub drivers: &'static [&'static str],
}

/// Every device role and its real drivers. Empty lists are devices whose drivers arrive with
/// later issues.
pub const ROLES: &[Role] = &[
    Role {
        key: "drive_base",
        what: "drive base",
        // Two CiA 402 track drives over CANopen (`crate::tracks`, `devices.canopen`).
        drivers: &["canopen_tracks"],
    },
    Role {
        key: "wifi",
        what: "WiFi adapters",
        // `devices.wifi_reader.source`: the Linux wireless stack (`crate::wifi`).
        drivers: &["auto", "nl80211", "proc_net_wireless"],
    },
    Role {
        key: "can",
        what: "CAN bus",
        drivers: &["socketcan"],
    },
    Role {
        key: "arm",
        what: "arm",
        drivers: &[],
    },
    Role {
        key: "force_sensor",
        what: "force sensor",
        drivers: &[],
    },
    Role {
        key: "epm",
        what: "EPM gripper's pulse driver",
        // The board's protocol over a serial port (`crate::epm`).
        drivers: &["serial"],
    },
    Role {
        key: "mavlink",
        what: "MAV autopilot (PX4, ArduPilot) over MAVLink 2",
        // `devices.mavlink.connection`'s schemes (`crate::mav`).
        drivers: &["udpin", "udpout", "serial"],
    },
    Role {
        key: "camera",
        what: "down camera",
        // `devices.camera.driver`: Video4Linux2 through a capture thread (`crate::camera`).
        drivers: &["v4l2"],
    },
];

/// The role of `key`, if it is one.
pub fn role(key: &str) -> Option<&'static Role> {
    ROLES.iter().find(|r| r.key == key)
}
