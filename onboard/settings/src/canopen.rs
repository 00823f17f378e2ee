//! The CANopen drive base in the robot file (`[devices.canopen]`) and its simulation and fault
//! scripts in the mission file (`[can]`).
//!
//! ```toml
//! [devices.canopen]
//! transport = "socketcan"     # or "hil": the simulated bus of another process (onboard run)
//! bit_rate = 1000000
//! sync_rate_hz = 100
//! [devices.canopen.tracks]
//! left_node = 1
//! right_node = 2
//! gear_ratio = 50.0
//! sprocket_radius_m = 0.09
//! slip_factor = 0.05
//! ```

use serde::{Deserialize, Serialize};

use crate::{Validator, non_negative, positive, within};

/// How `onboard run` reaches the bus (`onboard sim` always uses the in-process simulated bus).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CanTransport {
    /// A Linux SocketCAN interface (`devices.can`).
    Socketcan,
    /// The simulated bus of a world process over iceoryx2 (hardware in the loop).
    Hil,
}

/// The CANopen network of the drive base.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CanopenSettings {
    /// How the real program reaches the bus.
    pub transport: CanTransport,
    /// Bit rate, bit/s (the simulated bus runs at it; a SocketCAN interface must be set to it).
    #[serde(default = "default_bit_rate")]
    pub bit_rate: u32,
    /// SYNC rate, Hz: one SYNC every `control.rate_hz / sync_rate_hz` cycles (must divide it).
    pub sync_rate_hz: f64,
    /// Heartbeat producer time written to the drives, ms.
    #[serde(default = "default_heartbeat_ms")]
    pub heartbeat_ms: u16,
    /// The two track drives.
    pub tracks: TrackDrives,
}

fn default_bit_rate() -> u32 {
    1_000_000
}

fn default_heartbeat_ms() -> u16 {
    // Five heartbeats per 100 ms consumer timeout (the driver's default).
    20
}

/// The left and right track drives (CiA 402, cyclic synchronous velocity).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackDrives {
    /// Node id of the left track's drive.
    pub left_node: u8,
    /// Node id of the right track's drive.
    pub right_node: u8,
    /// Motor revolutions per sprocket revolution.
    pub gear_ratio: f64,
    /// Encoder increments per motor revolution.
    #[serde(default = "default_counts")]
    pub counts_per_motor_rev: f64,
    /// Motor rated torque (0x6076), N·m.
    #[serde(default = "default_rated_torque")]
    pub rated_torque_nm: f64,
    /// Sprocket pitch radius, m.
    pub sprocket_radius_m: f64,
    /// The slip prior: ground speed of a track = (1 - slip) × its sprocket's surface speed.
    pub slip_factor: f64,
    /// Automatic recoveries (bus restart, fault reset, new bring-up) before a fault latches.
    #[serde(default = "default_recoveries")]
    pub max_recoveries: u32,
    /// Time stopped after a fault before a recovery is tried, s.
    #[serde(default = "default_recovery_delay")]
    pub recovery_delay_s: f64,
}

fn default_counts() -> f64 {
    16_384.0
}

fn default_rated_torque() -> f64 {
    0.32
}

fn default_recoveries() -> u32 {
    3
}

fn default_recovery_delay() -> f64 {
    // Long enough for a quick stop from full speed to end and for a bus to settle.
    1.0
}

impl CanopenSettings {
    /// Checks every value (keys under `devices.canopen`); `control_hz` is the loop rate.
    pub(crate) fn validate(&self, control_hz: f64, v: &mut Validator) {
        let k = |s: &str| format!("devices.canopen.{s}");
        v.check(
            k("bit_rate"),
            within(f64::from(self.bit_rate), 10_000.0, 1_000_000.0),
        );
        v.check(k("sync_rate_hz"), positive(self.sync_rate_hz));
        if self.sync_rate_hz.is_finite() && self.sync_rate_hz > 0.0 {
            let div = control_hz / self.sync_rate_hz;
            if (div - div.round()).abs() > 1e-9 || div.round() < 1.0 {
                v.check(
                    k("sync_rate_hz"),
                    Err(format!(
                        "must divide control.rate_hz ({control_hz}) by a whole number, got {}",
                        self.sync_rate_hz
                    )),
                );
            }
        }
        v.check(
            k("heartbeat_ms"),
            within(f64::from(self.heartbeat_ms), 1.0, 1000.0),
        );
        let t = &self.tracks;
        for (key, n) in [("left_node", t.left_node), ("right_node", t.right_node)] {
            v.check(
                k(&format!("tracks.{key}")),
                within(f64::from(n), 1.0, 127.0),
            );
        }
        if t.left_node == t.right_node {
            v.check(
                k("tracks.right_node"),
                Err(format!("must differ from left_node ({})", t.left_node)),
            );
        }
        v.check(k("tracks.gear_ratio"), positive(t.gear_ratio));
        v.check(
            k("tracks.counts_per_motor_rev"),
            positive(t.counts_per_motor_rev),
        );
        v.check(k("tracks.rated_torque_nm"), positive(t.rated_torque_nm));
        v.check(k("tracks.sprocket_radius_m"), positive(t.sprocket_radius_m));
        v.check(k("tracks.slip_factor"), within(t.slip_factor, 0.0, 0.5));
        v.check(
            k("tracks.recovery_delay_s"),
            non_negative(t.recovery_delay_s),
        );
    }

    /// Control cycles per SYNC.
    pub fn sync_divisor(&self, control_hz: f64) -> u32 {
        (control_hz / self.sync_rate_hz).round().max(1.0) as u32
    }
}

/// The simulated CAN side of a mission (`[can]`): the true track slip and the fault scripts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CanSim {
    /// The simulator's true mean slip of both tracks (not the robot file's prior).
    #[serde(default = "default_true_slip")]
    pub track_slip: f64,
    /// Standard deviation of the true slip around its mean, per world step (seeded).
    #[serde(default = "default_slip_noise")]
    pub track_slip_noise: f64,
    /// Scripted faults.
    #[serde(default)]
    pub faults: CanFaults,
}

fn default_true_slip() -> f64 {
    // Our number for tracks on packed gravel; the robot files' prior is 0.05.
    0.06
}

fn default_slip_noise() -> f64 {
    0.01
}

impl Default for CanSim {
    fn default() -> Self {
        Self {
            track_slip: default_true_slip(),
            track_slip_noise: default_slip_noise(),
            faults: CanFaults::default(),
        }
    }
}

/// Which track a fault hits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Track {
    /// The left track's drive.
    #[default]
    Left,
    /// The right track's drive.
    Right,
}

/// Fault scripts of the simulated bus and drives (mission time, s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CanFaults {
    /// The controller's CAN node goes bus-off at this time.
    #[serde(default)]
    pub bus_off_at_s: Option<f64>,
    /// A track is blocked from this time (a load above the drive's current limit: it trips
    /// with EMCY 0x2310 over-current after its trip time).
    #[serde(default)]
    pub over_current_at_s: Option<f64>,
    /// For this long, s.
    #[serde(default = "default_block")]
    pub over_current_for_s: f64,
    /// The blocked track.
    #[serde(default)]
    pub over_current_track: Track,
    /// Frames are corrupted (CRC errors, error frames) from this time...
    #[serde(default)]
    pub corrupt_from_s: Option<f64>,
    /// ...until this time, s.
    #[serde(default)]
    pub corrupt_until_s: Option<f64>,
    /// Probability that a frame is corrupted meanwhile.
    #[serde(default = "default_corrupt")]
    pub corrupt_probability: f64,
}

impl Default for CanFaults {
    /// No fault.
    fn default() -> Self {
        Self {
            bus_off_at_s: None,
            over_current_at_s: None,
            over_current_for_s: default_block(),
            over_current_track: Track::Left,
            corrupt_from_s: None,
            corrupt_until_s: None,
            corrupt_probability: default_corrupt(),
        }
    }
}

fn default_block() -> f64 {
    1.0
}

fn default_corrupt() -> f64 {
    0.02
}

impl CanSim {
    /// Checks every value; keys under `can`.
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.check("can.track_slip", within(self.track_slip, 0.0, 0.5));
        v.check(
            "can.track_slip_noise",
            within(self.track_slip_noise, 0.0, 0.2),
        );
        let f = &self.faults;
        for (key, t) in [
            ("can.faults.bus_off_at_s", f.bus_off_at_s),
            ("can.faults.over_current_at_s", f.over_current_at_s),
            ("can.faults.corrupt_from_s", f.corrupt_from_s),
            ("can.faults.corrupt_until_s", f.corrupt_until_s),
        ] {
            if let Some(t) = t {
                v.check(key, non_negative(t));
            }
        }
        v.check(
            "can.faults.over_current_for_s",
            positive(f.over_current_for_s),
        );
        v.check(
            "can.faults.corrupt_probability",
            within(f.corrupt_probability, 0.0, 1.0),
        );
        if f.corrupt_until_s.is_some() && f.corrupt_from_s.is_none() {
            v.check(
                "can.faults.corrupt_until_s",
                Err("needs can.faults.corrupt_from_s".into()),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    fn robot_with(extra: &str) -> Result<crate::RobotConfig, String> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/robots");
        let tmp = std::env::temp_dir().join(format!(
            "canopen-{}-{}.toml",
            std::process::id(),
            extra.len()
        ));
        std::fs::write(
            &tmp,
            format!("base = {:?}\n{extra}\n", dir.join("ugv_can.toml")),
        )
        .expect("write");
        let r = crate::load_robot(&tmp).map_err(|e| e.to_string());
        let _ = std::fs::remove_file(&tmp);
        r
    }

    #[test]
    fn the_can_robot_loads_and_bad_values_are_named_by_key() {
        let r = robot_with("").expect("loads");
        let c = r.devices.canopen.expect("canopen");
        assert_eq!((c.tracks.left_node, c.tracks.right_node), (1, 2));
        assert_eq!(c.sync_divisor(r.control.rate_hz), 1);
        for (extra, key) in [
            (
                "[devices.canopen.tracks]\nslip_factor = 0.7",
                "devices.canopen.tracks.slip_factor",
            ),
            (
                "[devices.canopen.tracks]\nright_node = 1",
                "devices.canopen.tracks.right_node",
            ),
            (
                "[devices.canopen.tracks]\nleft_node = 200",
                "devices.canopen.tracks.left_node",
            ),
            (
                "[devices.canopen]\nsync_rate_hz = 30",
                "devices.canopen.sync_rate_hz",
            ),
            ("[devices.canopen]\ntransport = \"vcan\"", "transport"),
            ("[devices.canopen.tracks]\nsprocket = 0.1", "sprocket"),
        ] {
            let e = robot_with(extra).expect_err(extra);
            assert!(e.contains(key), "{extra}: {e}");
        }
    }
}
