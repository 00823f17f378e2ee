//! The tracked base's set-up, from the robot file (`geometry`, `limits`, `control`,
//! `devices.canopen`).

use canopen::NodeId;
use canopen::drive::{CyclicMode, DriveConfig, DriveScaling};
use hal::Nanos;
use settings::RobotConfig;
use settings::canopen::CanopenSettings;

use super::kinematics::{TrackGeometry, TwistLimits};

/// Everything the base needs to know.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedBaseConfig {
    /// The left track's drive.
    pub left: DriveConfig,
    /// The right track's drive.
    pub right: DriveConfig,
    /// Sprockets, track width, slip prior.
    pub geometry: TrackGeometry,
    /// The base's own command limits.
    pub limits: TwistLimits,
    /// The control period, ns.
    pub period_ns: Nanos,
    /// Cycles per SYNC.
    pub sync_divisor: u32,
    /// Recoveries per fault before it latches.
    pub max_recoveries: u32,
    /// Stopped time after a fault before a recovery, ns.
    pub recovery_delay_ns: Nanos,
}

impl TrackedBaseConfig {
    /// The base of `robot`; `None` when it has no `devices.canopen` (the robot file's checks
    /// have validated every value).
    pub fn from_robot(robot: &RobotConfig) -> Option<Self> {
        let c: &CanopenSettings = robot.devices.canopen.as_ref()?;
        let t = &c.tracks;
        let scaling = DriveScaling {
            counts_per_motor_rev: t.counts_per_motor_rev,
            gear_ratio: t.gear_ratio,
            rated_torque_nm: t.rated_torque_nm,
        };
        let period_ns = robot.period_ns();
        let sync_divisor = c.sync_divisor(robot.control.rate_hz);
        let drive = |node: u8| {
            let mut d = DriveConfig::new(NodeId::new(node)?, CyclicMode::Velocity, scaling);
            d.heartbeat_ms = c.heartbeat_ms;
            // Five heartbeats, and five SYNC periods without TPDOs (our choice: one lost frame
            // now and then is no alarm), never below the driver's defaults.
            d.heartbeat_timeout_ns = d
                .heartbeat_timeout_ns
                .max(5 * u64::from(c.heartbeat_ms) * 1_000_000);
            d.pdo_timeout_ns = d
                .pdo_timeout_ns
                .max(5 * period_ns * u64::from(sync_divisor));
            Some(d)
        };
        Some(Self {
            left: drive(t.left_node)?,
            right: drive(t.right_node)?,
            geometry: TrackGeometry {
                sprocket_radius_m: t.sprocket_radius_m,
                track_width_m: robot.geometry.track_width_m,
                slip: t.slip_factor,
            },
            limits: TwistLimits {
                max_linear_mps: robot.limits.max_linear_mps,
                max_angular_radps: robot.limits.max_angular_radps,
                max_linear_accel_mps2: robot.limits.max_linear_accel_mps2,
                max_angular_accel_radps2: robot.limits.max_angular_accel_radps2,
            },
            period_ns,
            sync_divisor,
            max_recoveries: t.max_recoveries,
            recovery_delay_ns: (t.recovery_delay_s * 1e9).round() as Nanos,
        })
    }
}
