//! What a CiA 402 drive driver is told at set-up: node, mode, units, timeouts, and the SDO
//! configuration it derives from them (PDO mappings, heartbeat, mode of operation).

use hal::Nanos;

use crate::cia402::{Mode, obj};
use crate::cob::{self, NodeId};
use crate::node::{DEVICE_TYPE, HEARTBEAT_TIME};
use crate::pdo::{self, MappedObject, PdoMapping};

/// The cyclic synchronous mode a drive runs in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CyclicMode {
    /// CSV (mode 9): a target velocity every SYNC (tracks).
    Velocity,
    /// CSP (mode 8): a target position every SYNC (arm joints).
    Position,
}

impl CyclicMode {
    /// The mode of operation (0x6060).
    pub const fn mode(self) -> Mode {
        match self {
            Self::Velocity => Mode::CyclicVelocity,
            Self::Position => Mode::CyclicPosition,
        }
    }

    /// The target object the RPDO carries (0x60FF or 0x607A).
    pub const fn target_object(self) -> u16 {
        match self {
            Self::Velocity => obj::TARGET_VELOCITY,
            Self::Position => obj::TARGET_POSITION,
        }
    }
}

/// Units between the drive (encoder increments at the motor, per mille of rated torque) and the
/// output shaft after the gear (rad, rad/s, N·m). Velocities are increments per second: the
/// driver leaves the drive's factor group (0x6091/0x6092) at 1:1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveScaling {
    /// Encoder increments per motor revolution.
    pub counts_per_motor_rev: f64,
    /// Motor revolutions per output revolution.
    pub gear_ratio: f64,
    /// Motor rated torque (0x6076), N·m.
    pub rated_torque_nm: f64,
}

impl DriveScaling {
    fn counts_per_rad(&self) -> f64 {
        self.counts_per_motor_rev * self.gear_ratio / core::f64::consts::TAU
    }

    /// Output angle (or angular velocity) to increments, rounded and saturated; NaN gives 0.
    pub fn to_counts(&self, rad: f64) -> i32 {
        let c = libm::round(rad * self.counts_per_rad());
        if c.is_nan() {
            0
        } else {
            c.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
        }
    }

    /// Increments (or increments/s) to output rad (or rad/s).
    pub fn to_rad(&self, counts: i32) -> f64 {
        f64::from(counts) / self.counts_per_rad()
    }

    /// Torque actual (per mille of motor rated torque) to output torque, N·m (losses ignored).
    pub fn to_torque_nm(&self, permille: i16) -> f64 {
        f64::from(permille) / 1000.0 * self.rated_torque_nm * self.gear_ratio
    }
}

/// Everything a drive driver needs to know.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveConfig {
    /// The drive's node id.
    pub node: NodeId,
    /// CSV or CSP.
    pub mode: CyclicMode,
    /// Units.
    pub scaling: DriveScaling,
    /// The heartbeat producer time written to the drive (0x1017), ms.
    pub heartbeat_ms: u16,
    /// No heartbeat for this long: the drive is lost.
    pub heartbeat_timeout_ns: Nanos,
    /// No response to an SDO request for this long: the request is retried.
    pub sdo_timeout_ns: Nanos,
    /// Retries of a timed-out SDO request before the bring-up fails.
    pub sdo_retries: u8,
    /// No boot-up (or operational heartbeat after NMT start) for this long: bring-up fails.
    pub boot_timeout_ns: Nanos,
    /// No TPDO with the statusword for this long while enabled: the drive is not following.
    pub pdo_timeout_ns: Nanos,
    /// Read 0x1000 first and refuse a device that is not a CiA 402 drive.
    pub check_device_type: bool,
}

impl DriveConfig {
    /// A configuration with our default timings:
    /// - heartbeat every 20 ms and lost after 100 ms: five missed heartbeats, so a frame lost
    ///   to a bus error now and then is no alarm, while a silent drive is found within 10
    ///   cycles of a 100 Hz loop;
    /// - SDO timeout 50 ms with 2 retries (drives answer SDO within a few ms);
    /// - boot-up within 1 s of a reset communication (drives we know boot in < 0.5 s);
    /// - a TPDO at least every 50 ms while enabled (every SYNC at 100 Hz-1 kHz: 5-50 lost).
    pub const fn new(node: NodeId, mode: CyclicMode, scaling: DriveScaling) -> Self {
        Self {
            node,
            mode,
            scaling,
            heartbeat_ms: 20,
            heartbeat_timeout_ns: 100_000_000,
            sdo_timeout_ns: 50_000_000,
            sdo_retries: 2,
            boot_timeout_ns: 1_000_000_000,
            pdo_timeout_ns: 50_000_000,
            check_device_type: true,
        }
    }
}

/// The PDOs the driver configures (our choice: byte-aligned, 6 bytes each, every SYNC):
/// RPDO1 controlword + target; TPDO1 statusword + position actual; TPDO2 velocity actual +
/// torque actual. Two TPDOs per drive keep every actual value fresh on each SYNC.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DriveMappings {
    /// RPDO1: 0x6040 (16) + 0x60FF or 0x607A (32).
    pub rpdo1: PdoMapping,
    /// TPDO1: 0x6041 (16) + 0x6064 (32).
    pub tpdo1: PdoMapping,
    /// TPDO2: 0x606C (32) + 0x6077 (16).
    pub tpdo2: PdoMapping,
}

impl DriveMappings {
    /// The mappings for `mode`.
    pub fn new(mode: CyclicMode) -> Self {
        let m = |objs: &[MappedObject]| PdoMapping::new(objs).unwrap_or_default();
        Self {
            rpdo1: m(&[
                MappedObject::new(obj::CONTROLWORD, 0, 16),
                MappedObject::new(mode.target_object(), 0, 32),
            ]),
            tpdo1: m(&[
                MappedObject::new(obj::STATUSWORD, 0, 16),
                MappedObject::new(obj::POSITION_ACTUAL, 0, 32),
            ]),
            tpdo2: m(&[
                MappedObject::new(obj::VELOCITY_ACTUAL, 0, 32),
                MappedObject::new(obj::TORQUE_ACTUAL, 0, 16),
            ]),
        }
    }
}

/// One SDO request of the bring-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConfigStep {
    /// Read (index, sub) and check it (the device type).
    Read(u16, u8),
    /// Write `len` bytes of `data` to (index, sub).
    Write {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Value, little-endian.
        data: [u8; 4],
        /// Bytes used.
        len: u8,
    },
}

impl ConfigStep {
    const fn write(index: u16, sub: u8, v: u32, len: u8) -> Self {
        Self::Write {
            index,
            sub,
            data: v.to_le_bytes(),
            len,
        }
    }

    /// The (index, sub) the step addresses.
    pub const fn address(&self) -> (u16, u8) {
        match *self {
            Self::Read(i, s)
            | Self::Write {
                index: i, sub: s, ..
            } => (i, s),
        }
    }
}

/// Bring-up steps at most: 2 + 3 PDOs × 7 + 3 disabled PDOs.
pub const MAX_CONFIG_STEPS: usize = 32;

/// The SDO configuration of a drive, in order: device type, heartbeat, mode, then each PDO
/// disabled, mapped, typed (SYNC every cycle) and enabled (CiA 301 §7.5.2.36's procedure);
/// TPDO3/4 and RPDO2 disabled so no stray default mapping loads the bus.
pub fn bring_up_steps(
    cfg: &DriveConfig,
    maps: &DriveMappings,
) -> heapless::Vec<ConfigStep, MAX_CONFIG_STEPS> {
    let mut v = heapless::Vec::new();
    let n = cfg.node;
    let mut add = |s: ConfigStep| {
        // 26 steps fit in 32: the push cannot fail.
        let _ = v.push(s);
    };
    if cfg.check_device_type {
        add(ConfigStep::Read(DEVICE_TYPE, 0));
    }
    add(ConfigStep::write(
        HEARTBEAT_TIME,
        0,
        u32::from(cfg.heartbeat_ms),
        2,
    ));
    add(ConfigStep::write(
        obj::MODES_OF_OPERATION,
        0,
        cfg.mode.mode() as i8 as u8 as u32,
        1,
    ));
    let pdos = [
        (
            pdo::RPDO_COMM,
            pdo::RPDO_MAP,
            cob::of(cob::RPDO[0], n),
            &maps.rpdo1,
        ),
        (
            pdo::TPDO_COMM,
            pdo::TPDO_MAP,
            cob::of(cob::TPDO[0], n),
            &maps.tpdo1,
        ),
        (
            pdo::TPDO_COMM + 1,
            pdo::TPDO_MAP + 1,
            cob::of(cob::TPDO[1], n),
            &maps.tpdo2,
        ),
    ];
    for (comm, map, cob_id, mapping) in pdos {
        add(ConfigStep::write(
            comm,
            1,
            pdo::COB_INVALID | u32::from(cob_id),
            4,
        ));
        add(ConfigStep::write(map, 0, 0, 1));
        for (k, o) in mapping.objects().iter().enumerate() {
            add(ConfigStep::write(map, k as u8 + 1, o.to_u32(), 4));
        }
        add(ConfigStep::write(map, 0, mapping.objects().len() as u32, 1));
        add(ConfigStep::write(comm, 2, 1, 1));
        add(ConfigStep::write(comm, 1, u32::from(cob_id), 4));
    }
    for (comm, base) in [
        (pdo::RPDO_COMM + 1, cob::RPDO[1]),
        (pdo::TPDO_COMM + 2, cob::TPDO[2]),
        (pdo::TPDO_COMM + 3, cob::TPDO[3]),
    ] {
        add(ConfigStep::write(
            comm,
            1,
            pdo::COB_INVALID | u32::from(cob::of(base, n)),
            4,
        ));
    }
    v
}
