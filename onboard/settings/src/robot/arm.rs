//! The arm of a robot file (`[arm]`): six CiA 402 joints on CAN with their DH parameters,
//! limits and units, the tool, the home pose and the jerk limits of free motions.

use serde::{Deserialize, Serialize};

use crate::{Validator, finite, positive, within};

/// Joints the arm has (a Jaco2-like six-joint arm).
pub const ARM_JOINTS: usize = 6;

/// `[arm]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSettings {
    /// The joints, base to wrist (`[[arm.joints]]`), exactly six.
    pub joints: Vec<JointSettings>,
    /// Flange to tool tip along the flange's z axis (sensor plus probe), m.
    pub tool_z_m: f64,
    /// Joint positions the arm starts from and returns to, rad (six).
    pub home_rad: Vec<f64>,
    /// Damping λ of the DLS IK.
    #[serde(default = "default_damping")]
    pub ik_damping: f64,
    /// Per-joint jerk limits of free motions (Ruckig).
    pub motion: MotionLimits,
    /// CANopen timing of the joints.
    #[serde(default)]
    pub canopen: ArmCanopen,
}

fn default_damping() -> f64 {
    // Our choice: small beside the Jacobian's singular values away from singularities
    // (0.1-1 m for this arm), so tracking is nearly exact, large enough to bound steps near them.
    0.02
}

/// One joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSettings {
    /// CANopen node id, 1-127.
    pub node: u8,
    /// DH link length a, m.
    pub a_m: f64,
    /// DH link twist α, rad.
    pub alpha_rad: f64,
    /// DH link offset d, m.
    pub d_m: f64,
    /// DH joint angle offset, rad.
    #[serde(default)]
    pub theta_offset_rad: f64,
    /// Lowest position, rad.
    pub min_rad: f64,
    /// Highest position, rad.
    pub max_rad: f64,
    /// Largest speed, rad/s.
    pub max_velocity_radps: f64,
    /// Largest output torque before the controller stops pushing, N·m.
    pub max_torque_nm: f64,
    /// Motor revolutions per joint revolution.
    pub gear_ratio: f64,
    /// Encoder increments per motor revolution.
    pub counts_per_motor_rev: f64,
    /// Motor rated torque (0x6076), N·m.
    pub rated_torque_nm: f64,
}

/// Jerk-limited free motions, per joint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionLimits {
    /// rad/s.
    pub max_velocity_radps: f64,
    /// rad/s².
    pub max_acceleration_radps2: f64,
    /// rad/s³.
    pub max_jerk_radps3: f64,
}

/// CANopen timing of the joints.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmCanopen {
    /// Heartbeat producer time written to each joint, ms.
    #[serde(default = "default_hb")]
    pub heartbeat_ms: u16,
    /// No heartbeat for this long: the joint is lost, ms.
    #[serde(default = "default_hb_timeout")]
    pub heartbeat_timeout_ms: u32,
    /// A faulted joint is reset after this long, and again as long as the fault lasts, ms.
    #[serde(default = "default_recover")]
    pub recover_after_ms: u32,
    /// Bus errors within 100 ms beyond which the arm stops pushing.
    #[serde(default = "default_bus_errors")]
    pub bus_error_limit: u32,
}

fn default_hb() -> u16 {
    20
}
fn default_hb_timeout() -> u32 {
    // Five heartbeats: a lost frame now and then is no alarm.
    100
}
fn default_recover() -> u32 {
    1000
}
fn default_bus_errors() -> u32 {
    // Our choice: a destroyed frame now and then is what a noisy bus does; 10 in 100 ms (of
    // about 400 frames) means the bus cannot be trusted with a push.
    10
}

impl Default for ArmCanopen {
    fn default() -> Self {
        Self {
            heartbeat_ms: default_hb(),
            heartbeat_timeout_ms: default_hb_timeout(),
            recover_after_ms: default_recover(),
            bus_error_limit: default_bus_errors(),
        }
    }
}

impl ArmSettings {
    /// Checks every value; keys under `arm.`.
    pub(crate) fn validate(&self, v: &mut Validator) {
        if self.joints.len() != ARM_JOINTS {
            v.check(
                "arm.joints",
                Err(format!(
                    "must list {ARM_JOINTS} joints, got {}",
                    self.joints.len()
                )),
            );
        }
        if self.home_rad.len() != ARM_JOINTS {
            v.check(
                "arm.home_rad",
                Err(format!(
                    "must hold {ARM_JOINTS} positions, got {}",
                    self.home_rad.len()
                )),
            );
        }
        for (i, j) in self.joints.iter().enumerate() {
            let k = |n: &str| format!("arm.joints[{i}].{n}");
            v.check(k("node"), within(f64::from(j.node), 1.0, 127.0));
            if self.joints[..i].iter().any(|o| o.node == j.node) {
                v.check(k("node"), Err(format!("node {} is used twice", j.node)));
            }
            v.check(k("a_m"), finite(j.a_m));
            v.check(k("alpha_rad"), finite(j.alpha_rad));
            v.check(k("d_m"), finite(j.d_m));
            v.check(k("theta_offset_rad"), finite(j.theta_offset_rad));
            v.check(k("min_rad"), finite(j.min_rad));
            v.check(k("max_rad"), finite(j.max_rad));
            if j.max_rad <= j.min_rad {
                v.check(k("max_rad"), Err("must be above min_rad".into()));
            }
            if let Some(h) = self.home_rad.get(i)
                && !(j.min_rad..=j.max_rad).contains(h)
            {
                v.check(
                    format!("arm.home_rad[{i}]"),
                    Err("lies outside the joint's limits".into()),
                );
            }
            v.check(k("max_velocity_radps"), positive(j.max_velocity_radps));
            v.check(k("max_torque_nm"), positive(j.max_torque_nm));
            v.check(k("gear_ratio"), positive(j.gear_ratio));
            v.check(k("counts_per_motor_rev"), positive(j.counts_per_motor_rev));
            v.check(k("rated_torque_nm"), positive(j.rated_torque_nm));
        }
        v.check("arm.tool_z_m", finite(self.tool_z_m));
        v.check("arm.ik_damping", within(self.ik_damping, 1e-6, 1.0));
        let m = &self.motion;
        v.check(
            "arm.motion.max_velocity_radps",
            positive(m.max_velocity_radps),
        );
        v.check(
            "arm.motion.max_acceleration_radps2",
            positive(m.max_acceleration_radps2),
        );
        v.check("arm.motion.max_jerk_radps3", positive(m.max_jerk_radps3));
        let c = &self.canopen;
        v.check(
            "arm.canopen.heartbeat_ms",
            within(f64::from(c.heartbeat_ms), 1.0, 10_000.0),
        );
        if c.heartbeat_timeout_ms <= u32::from(c.heartbeat_ms) {
            v.check(
                "arm.canopen.heartbeat_timeout_ms",
                Err("must be longer than heartbeat_ms".into()),
            );
        }
        v.check(
            "arm.canopen.recover_after_ms",
            positive(f64::from(c.recover_after_ms)),
        );
    }
}
