//! The robot file: geometry, limits, control rates and budgets, real-time options, backend.

use serde::{Deserialize, Serialize};

use crate::radio::RobotRadio;
use crate::wifi_devices::{WifiAdapter, WifiReader};
use crate::{Validator, non_negative, positive, within};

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
    /// WiFi adapters and the DoA task; without it the controller runs no radio task.
    #[serde(default)]
    pub radio: Option<RobotRadio>,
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
    /// Odometry older than this is stale: safe state, s.
    pub odometry_timeout_s: f64,
    /// No answer from the planner for this long: safe state, s.
    pub planner_timeout_s: f64,
    /// How often the controller pings the planner, s.
    pub planner_ping_period_s: f64,
    /// Consecutive cycles over their period before the safe state.
    pub overrun_limit: u32,
    /// Pure-pursuit look-ahead distance, m.
    pub lookahead_m: f64,
    /// Per-task compute budgets.
    pub budgets_us: Budgets,
}

/// Compute budget of each controller task, µs; a task over budget is counted and logged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Budgets {
    /// State estimation.
    pub state_estimator: f64,
    /// Plan bookkeeping.
    pub plan_client: f64,
    /// Path following.
    pub path_follower: f64,
    /// Safety supervision.
    pub safety: f64,
    /// Radio (RSS samples and DoA); optional, so older robot files still load.
    #[serde(default = "default_radio_budget")]
    pub radio: f64,
}

fn default_radio_budget() -> f64 {
    // The world-fit DoA solves a small weighted least-squares problem on each new RSS sample
    // (5 Hz); the cycles in between only filter. Generous for the 2-core CI machine.
    300.0
}

/// Real-time options; each falls back with a warning when the OS refuses it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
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
}

fn default_priority() -> i32 {
    // Below the kernel's threaded IRQ handlers (50) would starve us of nothing but the network;
    // 80 is the usual choice for a robot's control loop.
    80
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
}

impl RobotConfig {
    /// The control period, ns.
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.control.rate_hz).round() as u64
    }

    /// The radio section, or the defaults (annex C's five adapters, the world-fit DoA) when the
    /// file has none.
    pub fn radio_or_default(&self) -> RobotRadio {
        self.radio.clone().unwrap_or_default()
    }

    /// Checks every value's range; `Err((key, reason))` for the first that is out.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let mut v = Validator::new();
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            v.check(
                "name",
                Err(format!(
                    "must be non-empty ASCII letters, digits, '_' or '-', got {:?}",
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
        let c = &self.control;
        v.check("control.rate_hz", within(c.rate_hz, 1.0, 20_000.0));
        v.check("control.odometry_timeout_s", positive(c.odometry_timeout_s));
        v.check("control.planner_timeout_s", positive(c.planner_timeout_s));
        v.check(
            "control.planner_ping_period_s",
            positive(c.planner_ping_period_s),
        );
        if c.planner_ping_period_s.is_finite() && c.planner_ping_period_s >= c.planner_timeout_s {
            v.check(
                "control.planner_ping_period_s",
                Err("must be shorter than control.planner_timeout_s".into()),
            );
        }
        v.check(
            "control.overrun_limit",
            if c.overrun_limit >= 1 {
                Ok(())
            } else {
                Err("must be at least 1".into())
            },
        );
        v.check("control.lookahead_m", positive(c.lookahead_m));
        let b = &c.budgets_us;
        v.check(
            "control.budgets_us.state_estimator",
            non_negative(b.state_estimator),
        );
        v.check(
            "control.budgets_us.plan_client",
            non_negative(b.plan_client),
        );
        v.check(
            "control.budgets_us.path_follower",
            non_negative(b.path_follower),
        );
        v.check("control.budgets_us.safety", non_negative(b.safety));
        v.check("control.budgets_us.radio", non_negative(b.radio));
        if let Some(r) = &self.radio
            && let Err((key, reason)) = r.validate()
        {
            v.check(key, Err(reason));
        }
        v.check(
            "realtime.priority",
            within(self.realtime.priority as f64, 1.0, 99.0),
        );
        let d = &self.devices;
        let radio = self.radio_or_default();
        crate::wifi_devices::validate(&d.wifi, &d.wifi_reader, &radio.adapters, &mut v);
        v.finish()
    }
}
