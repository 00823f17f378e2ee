//! The robot file: geometry, limits, control rates and budgets, real-time options, backend.

use serde::{Deserialize, Serialize};

pub mod arm;
pub mod force_sensor;
#[cfg(test)]
mod tests;

use crate::graph::GraphSpec;
use crate::radio::RobotRadio;
use crate::wifi_devices::{WifiAdapter, WifiReader};
use crate::{Validator, positive, within};

/// Which hardware backend the robot runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The simulated world of `sim_hal`.
    Sim,
    /// The real drivers of `onboard/drivers`.
    Real,
}

/// What kind of robot this is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotKind {
    /// Tracked or differential ground vehicle.
    Ugv,
    /// Micro air vehicle.
    Mav,
}

/// A robot file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// Robot name, used in logs and service names.
    pub name: String,
    /// Kind of robot.
    pub kind: RobotKind,
    /// Hardware backend.
    pub backend: Backend,
    /// Body geometry.
    pub geometry: Geometry,
    /// Motion limits.
    pub limits: Limits,
    /// Control loop settings.
    pub control: Control,
    /// Real-time options of the controller thread.
    #[serde(default)]
    pub realtime: Realtime,
    /// Real devices, for the real backend.
    #[serde(default)]
    pub devices: Devices,
    /// The WiFi adapters' geometry and antennas; without it the annex C defaults.
    #[serde(default)]
    pub radio: Option<RobotRadio>,
    /// The down camera, when the robot has one (a MAV's picking camera).
    #[serde(default)]
    pub camera: Option<CameraSettings>,
    /// The arm, when the robot has one ([`arm`]).
    #[serde(default)]
    pub arm: Option<arm::ArmSettings>,
    /// The wrist force sensor, when the robot has one ([`force_sensor`]).
    #[serde(default)]
    pub force_sensor: Option<force_sensor::ForceSensorSettings>,
    /// The task graph the controller runs ([`crate::graph`]).
    pub graph: GraphSpec,
}

/// Body geometry of a ground vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Geometry {
    /// Radius of the circle that contains the footprint, m.
    pub radius_m: f64,
    /// Distance between the tracks (wheels), m.
    pub track_width_m: f64,
}

/// Motion limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Forward speed, m/s.
    pub max_linear_mps: f64,
    /// Yaw rate, rad/s.
    pub max_angular_radps: f64,
    /// Forward acceleration, m/s².
    pub max_linear_accel_mps2: f64,
    /// Yaw acceleration, rad/s².
    pub max_angular_accel_radps2: f64,
}

/// Control loop settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Control {
    /// Loop rate, Hz.
    pub rate_hz: f64,
}

/// Real-time options; each falls back with a warning when the OS refuses it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Realtime {
    /// Run the controller thread under `SCHED_FIFO`.
    #[serde(default)]
    pub sched_fifo: bool,
    /// `SCHED_FIFO` priority (1-99).
    #[serde(default = "default_priority")]
    pub priority: i32,
    /// Lock all pages in memory (`mlockall`).
    #[serde(default)]
    pub mlockall: bool,
    /// Pin the controller thread to this CPU.
    #[serde(default)]
    pub cpu: Option<usize>,
    /// Hold a PM QoS request for zero wake-up latency (`/dev/cpu_dma_latency` open at 0, as
    /// `cyclictest` does) while the loop runs, so the CPU does not sink into deep idle states
    /// between cycles.
    #[serde(default)]
    pub pm_qos: bool,
}

impl Default for Realtime {
    /// Nothing asked of the OS (a development machine); the priority if `sched_fifo` is set.
    fn default() -> Self {
        Self {
            sched_fifo: false,
            priority: default_priority(),
            mlockall: false,
            cpu: None,
            pm_qos: false,
        }
    }
}

fn default_priority() -> i32 {
    // Below the kernel's threaded IRQ handlers (50) would starve us of nothing but the network;
    // 80 is the usual choice for a robot's control loop.
    80
}

/// A down-facing camera and its detector (`[camera]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSettings {
    /// The calibrated intrinsics (OpenCV's fisheye model).
    pub intrinsics: hal::camera::FisheyeIntrinsics,
    /// The calibrated mount on the body.
    pub mount: hal::camera::CameraMount,
    /// Frame rate, Hz.
    pub rate_hz: f64,
    /// The detector's settings (`vision::detect::DetectorConfig`; checked where the detector is
    /// built: this crate knows no algorithm).
    #[serde(default)]
    pub detector: toml::Table,
}

/// Real devices of the robot, by role; `None` means the robot does not have that device.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Devices {
    /// Drive base driver name.
    #[serde(default)]
    pub drive_base: Option<String>,
    /// WiFi adapters in adapter order: each a Linux interface and its placement
    /// ([`crate::wifi_devices`]; a bare interface name is placed by its position).
    #[serde(default)]
    pub wifi: Vec<WifiAdapter>,
    /// How the real WiFi driver samples the adapters.
    #[serde(default)]
    pub wifi_reader: WifiReader,
    /// CAN interface of the arm and force sensor (for example `can0`).
    #[serde(default)]
    pub can: Option<String>,
    /// Arm driver name.
    #[serde(default)]
    pub arm: Option<String>,
    /// Force sensor driver name.
    #[serde(default)]
    pub force_sensor: Option<String>,
    /// The CANopen drive base (`drive_base = "canopen_tracks"`): bus and track drives.
    #[serde(default)]
    pub canopen: Option<crate::canopen::CanopenSettings>,
    /// The MAV's autopilot over MAVLink 2 ([`crate::mavlink`]).
    #[serde(default)]
    pub mavlink: Option<crate::mavlink::MavlinkSettings>,
    /// The MAV's EPM gripper board ([`crate::mav_devices::EpmDevice`]).
    #[serde(default)]
    pub epm: Option<crate::mav_devices::EpmDevice>,
    /// The MAV's down camera ([`crate::mav_devices::CameraDevice`]).
    #[serde(default)]
    pub camera: Option<crate::mav_devices::CameraDevice>,
}

/// The longest robot name: service names are `<namespace>/<robot>/<topic>` within iceoryx2's
/// 255 bytes, and namespaces (about 30) and topics (about 40) take the rest with room to spare.
pub const MAX_ROBOT_NAME_LEN: usize = 64;

impl RobotConfig {
    /// The control period, ns.
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.control.rate_hz).round() as u64
    }

    /// The radio section, or the defaults (annex C's five adapters) when the file has none.
    pub fn radio_or_default(&self) -> RobotRadio {
        self.radio.clone().unwrap_or_default()
    }

    /// Checks every value's range; `Err((key, reason))` for the first that is out.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let mut v = Validator::new();
        if self.name.is_empty()
            || self.name.len() > MAX_ROBOT_NAME_LEN
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            v.check(
                "name",
                Err(format!(
                    "must be 1 to {MAX_ROBOT_NAME_LEN} ASCII letters, digits, '_' or '-' \
                     (it is part of every iceoryx2 service name, at most 255 bytes), got {:?}",
                    self.name
                )),
            );
        }
        v.check("geometry.radius_m", positive(self.geometry.radius_m));
        v.check(
            "geometry.track_width_m",
            positive(self.geometry.track_width_m),
        );
        v.check(
            "limits.max_linear_mps",
            positive(self.limits.max_linear_mps),
        );
        v.check(
            "limits.max_angular_radps",
            positive(self.limits.max_angular_radps),
        );
        v.check(
            "limits.max_linear_accel_mps2",
            positive(self.limits.max_linear_accel_mps2),
        );
        v.check(
            "limits.max_angular_accel_radps2",
            positive(self.limits.max_angular_accel_radps2),
        );
        v.check(
            "control.rate_hz",
            within(self.control.rate_hz, 1.0, 20_000.0),
        );
        if let Some(r) = &self.radio
            && let Err((key, reason)) = r.validate()
        {
            v.check(key, Err(reason));
        }
        v.check(
            "realtime.priority",
            within(self.realtime.priority as f64, 1.0, 99.0),
        );
        if let Some(a) = &self.arm {
            a.validate(&mut v);
        }
        if let Some(f) = &self.force_sensor {
            f.validate(&mut v);
        }
        let d = &self.devices;
        let radio = self.radio_or_default();
        crate::wifi_devices::validate(&d.wifi, &d.wifi_reader, &radio.adapters, &mut v);
        if let Some(c) = &d.canopen {
            c.validate(self.control.rate_hz, &mut v);
        }
        if let Some(m) = &d.mavlink {
            m.validate(self.control.rate_hz, &mut v);
        }
        if let Some(e) = &d.epm {
            e.validate(&mut v);
        }
        if let Some(c) = &d.camera {
            c.validate(&mut v);
        }
        if self.control.rate_hz.is_finite() && self.control.rate_hz > 0.0 {
            self.graph.validate(1e6 / self.control.rate_hz, &mut v);
        }
        v.finish()
    }
}
