//! The electro-permanent magnet (EPM) pulse driver of the MAV gripper, and the grip check that
//! combines its state with the MAV's estimated external force ([`grip`], the aerial-picking
//! paper's eq. 5).

pub mod grip;

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::device::Device;
use crate::reading::Reading;

/// What the EPM should become.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EpmCommand {
    /// Pulse to magnetize: the gripper holds.
    Magnetize,
    /// Pulse to demagnetize: the gripper releases.
    Demagnetize,
}

/// A pulse request to the EPM's endpoint: sent once each time `seq` changes, so a task writes
/// it every cycle without pulsing twice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct EpmRequest {
    /// Bumped for each new request.
    pub seq: u32,
    /// The pulse; `None` asks nothing.
    pub command: Option<EpmCommand>,
}

/// The magnet's state as the driver knows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum EpmState {
    /// Not known since power-up.
    #[default]
    Unknown,
    /// Magnetized (holding).
    Magnetized,
    /// Demagnetized (released).
    Demagnetized,
    /// A pulse is in progress.
    Pulsing,
    /// A fault is latched and the magnet's state is not known (a pulse was cut short);
    /// [`EpmStatus::faults`] says which. A fault that leaves the magnet's state known (the
    /// capacitor stopped charging, say) reports that state, with the fault in `faults`.
    Fault,
}

/// Faults the pulse driver has latched (a bit set; it clears them only on an explicit request).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash, Serialize, Deserialize)]
pub struct EpmFaults(pub u8);

impl EpmFaults {
    /// The coil current passed the over-current trip; the pulse was cut short.
    pub const OVER_CURRENT: EpmFaults = EpmFaults(1 << 0);
    /// The capacitor did not reach the charge a pulse needs in time.
    pub const NOT_CHARGING: EpmFaults = EpmFaults(1 << 1);
    /// The H-bridge reported a fault.
    pub const BRIDGE: EpmFaults = EpmFaults(1 << 2);
    /// The driver's watchdog: its loop stalled during a pulse, or it was reset.
    pub const WATCHDOG: EpmFaults = EpmFaults(1 << 3);

    /// True when no fault is latched.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// True when every bit of `other` is set.
    pub const fn contains(self, other: EpmFaults) -> bool {
        self.0 & other.0 == other.0
    }
}

/// Why the pulse driver refused a request.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum EpmRefusal {
    /// The pulse capacitor is below the charge a pulse needs.
    NotCharged,
    /// The minimum interval since the last pulse has not passed.
    TooSoon,
    /// The duty limit (coil heating) would be exceeded.
    Duty,
    /// A fault is latched.
    Faulted,
    /// A pulse is in progress.
    Busy,
    /// The request or its value is invalid.
    Invalid,
    /// A fault could not be cleared: its cause is still present.
    Unsafe,
}

/// The driver's status.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EpmStatus {
    /// Magnet state.
    pub state: EpmState,
    /// Pulse capacitor voltage, V.
    pub capacitor_v: f32,
    /// Pulses fired since power-up.
    pub pulse_count: u32,
    /// The capacitor holds the charge a pulse needs.
    pub ready: bool,
    /// The charger is on.
    pub charging: bool,
    /// Latched faults.
    pub faults: EpmFaults,
    /// Energy of every pulse since the driver powered up, J.
    pub energy_used_j: f32,
    /// The driver's last refusal since it powered up.
    pub last_refusal: Option<EpmRefusal>,
}

/// An EPM pulse driver. Its safe state is to keep the magnet as it is: no command.
pub trait EpmDriver: Device {
    /// Requests a pulse; returns `Busy` while one is in progress.
    fn request(&mut self, cmd: EpmCommand, now: Nanos) -> Result<(), Self::Error>;

    /// The latest status, with its status.
    fn read_status(&mut self, now: Nanos) -> Reading<EpmStatus>;
}
