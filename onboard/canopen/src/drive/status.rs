//! What a drive driver reports every cycle: its phase, the drive's CiA 402 state, the actual
//! values in output units, and a fault a safety task can act on.

use hal::Nanos;

use crate::cia402::State;
use crate::emcy::Emcy;
use crate::sdo::AbortCode;

/// Where the driver is in the drive's life.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DrivePhase {
    /// Not started.
    #[default]
    Offline,
    /// NMT reset communication sent; waiting for the boot-up.
    Booting,
    /// SDO configuration under way (step number).
    Configuring(u8),
    /// NMT start sent; waiting for the operational heartbeat.
    Starting,
    /// Operational; the controlword sequence brings the drive to operation enabled.
    Enabling,
    /// Operation enabled: the drive follows the target.
    Enabled,
    /// Enable withdrawn: the power stage is off (ready to switch on).
    Disabled,
    /// Quick stop requested.
    QuickStop,
    /// A fault ([`DriveStatus::fault`]); a fault reset recovers.
    Faulted,
}

/// Why a drive is faulted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DriveFault {
    /// The drive reported an error by EMCY (code 0x2310 over-current, ...) or its statusword
    /// shows a fault after one.
    Emcy(u16),
    /// The statusword shows a fault and no EMCY said why.
    Drive,
    /// No heartbeat within the consumer time.
    HeartbeatLost,
    /// The bus went bus-off.
    BusOff,
    /// The drive booted again without being asked (a reset or power loss).
    NodeReset,
    /// No TPDO while enabled within the PDO timeout.
    PdoTimeout,
    /// An SDO request of the bring-up failed (`None`: timed out after every retry).
    Sdo {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// The abort code.
        code: Option<AbortCode>,
    },
    /// The device is not a CiA 402 drive (object 0x1000).
    WrongDevice(u32),
    /// No boot-up or operational heartbeat in time.
    BootTimeout,
}

impl DriveFault {
    /// True for faults of the link or the bring-up: recovery starts the bring-up again (NMT
    /// reset communication). False for the drive's own faults: a controlword fault reset.
    pub const fn needs_bring_up(self) -> bool {
        !matches!(self, Self::Emcy(_) | Self::Drive)
    }

    /// A short, stable name for logs and reports.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Emcy(_) => "emcy",
            Self::Drive => "drive_fault",
            Self::HeartbeatLost => "heartbeat_lost",
            Self::BusOff => "bus_off",
            Self::NodeReset => "node_reset",
            Self::PdoTimeout => "pdo_timeout",
            Self::Sdo { .. } => "sdo",
            Self::WrongDevice(_) => "wrong_device",
            Self::BootTimeout => "boot_timeout",
        }
    }
}

/// The raw values of the drive's TPDOs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Actuals {
    /// Statusword (0x6041).
    pub statusword: u16,
    /// Position actual (0x6064), increments.
    pub position_counts: i32,
    /// Velocity actual (0x606C), increments/s.
    pub velocity_counts: i32,
    /// Torque actual (0x6077), per mille of rated torque.
    pub torque_permille: i16,
}

/// Counts of what happened since start-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DriveCounters {
    /// TPDOs received.
    pub tpdos: u64,
    /// EMCY messages received (resets included).
    pub emcys: u32,
    /// Faults declared.
    pub faults: u32,
    /// SDO requests retried after a timeout.
    pub sdo_retries: u32,
    /// Bus errors seen (corrupted frames, error frames, overruns).
    pub bus_errors: u32,
    /// Bring-ups started.
    pub bring_ups: u32,
}

/// One cycle's report of a drive.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveStatus {
    /// The driver's phase.
    pub phase: DrivePhase,
    /// The drive's CiA 402 state from its last statusword.
    pub state: Option<State>,
    /// The fault, while faulted.
    pub fault: Option<DriveFault>,
    /// The last emergency message.
    pub last_emcy: Option<Emcy>,
    /// Raw actual values.
    pub actual: Actuals,
    /// Output position, rad.
    pub position_rad: f64,
    /// Output velocity, rad/s.
    pub velocity_radps: f64,
    /// Output torque, N·m.
    pub torque_nm: f64,
    /// When the statusword TPDO last arrived (hal clock).
    pub stamp_ns: Nanos,
    /// A TPDO arrived since the last cycle.
    pub fresh: bool,
    /// Counters.
    pub counters: DriveCounters,
}

impl DriveStatus {
    /// True when the drive follows its target.
    pub fn is_enabled(&self) -> bool {
        self.phase == DrivePhase::Enabled
    }
}

/// What the control loop asks of a drive this cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveCommand {
    /// Bring the drive to operation enabled (false: power stage off).
    pub enable: bool,
    /// Quick stop (wins over `enable`).
    pub quick_stop: bool,
    /// Recover from a fault: on the rising edge, a controlword fault reset or a new bring-up.
    pub fault_reset: bool,
    /// Output velocity (CSV), rad/s, or output position (CSP), rad.
    pub target: f64,
}
