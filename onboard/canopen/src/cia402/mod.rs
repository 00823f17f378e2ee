//! CiA 402 drives (IEC 61800-7-201): the objects, the power drive system's state machine as the
//! statusword shows it, the controlword commands, and the modes of operation.
//! [`device`] is the drive's side of the state machine (the simulated drive runs it).

pub mod device;

pub use device::Cia402Device;

/// Object indexes of CiA 402 used here (CiA 402-2 §8.4 / IEC 61800-7-201 §6.3).
pub mod obj {
    /// Error code (UNSIGNED16): the last error's EMCY code.
    pub const ERROR_CODE: u16 = 0x603F;
    /// Controlword (UNSIGNED16).
    pub const CONTROLWORD: u16 = 0x6040;
    /// Statusword (UNSIGNED16).
    pub const STATUSWORD: u16 = 0x6041;
    /// Quick stop option code (INTEGER16).
    pub const QUICK_STOP_OPTION: u16 = 0x605A;
    /// Modes of operation (INTEGER8).
    pub const MODES_OF_OPERATION: u16 = 0x6060;
    /// Modes of operation display (INTEGER8).
    pub const MODES_DISPLAY: u16 = 0x6061;
    /// Position actual value (INTEGER32, increments).
    pub const POSITION_ACTUAL: u16 = 0x6064;
    /// Velocity actual value (INTEGER32, increments/s here).
    pub const VELOCITY_ACTUAL: u16 = 0x606C;
    /// Target torque (INTEGER16, per mille of rated torque).
    pub const TARGET_TORQUE: u16 = 0x6071;
    /// Max torque (UNSIGNED16, per mille of rated torque).
    pub const MAX_TORQUE: u16 = 0x6072;
    /// Max current (UNSIGNED16, per mille of rated current).
    pub const MAX_CURRENT: u16 = 0x6073;
    /// Motor rated current (UNSIGNED32, mA).
    pub const MOTOR_RATED_CURRENT: u16 = 0x6075;
    /// Motor rated torque (UNSIGNED32, mN·m).
    pub const MOTOR_RATED_TORQUE: u16 = 0x6076;
    /// Torque actual value (INTEGER16, per mille of rated torque).
    pub const TORQUE_ACTUAL: u16 = 0x6077;
    /// Current actual value (INTEGER16, per mille of rated current).
    pub const CURRENT_ACTUAL: u16 = 0x6078;
    /// Target position (INTEGER32, increments).
    pub const TARGET_POSITION: u16 = 0x607A;
    /// Quick stop deceleration (UNSIGNED32, increments/s²).
    pub const QUICK_STOP_DECELERATION: u16 = 0x6085;
    /// Supported drive modes (UNSIGNED32, bit n-1 for mode n... CiA 402: bit 7 CSP, bit 8 CSV).
    pub const SUPPORTED_MODES: u16 = 0x6502;
    /// Target velocity (INTEGER32, increments/s here).
    pub const TARGET_VELOCITY: u16 = 0x60FF;
}

/// Device type of a CiA 402 drive: object 0x1000's low 16 bits are the profile number 402.
pub const DEVICE_PROFILE: u32 = 402;

/// Modes of operation (object 0x6060).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i8)]
pub enum Mode {
    /// Profile position.
    ProfilePosition = 1,
    /// Profile velocity.
    ProfileVelocity = 3,
    /// Homing.
    Homing = 6,
    /// Cyclic synchronous position: a new target position every SYNC.
    CyclicPosition = 8,
    /// Cyclic synchronous velocity: a new target velocity every SYNC.
    CyclicVelocity = 9,
    /// Cyclic synchronous torque.
    CyclicTorque = 10,
}

impl Mode {
    /// The mode of a 0x6060/0x6061 value.
    pub const fn from_i8(v: i8) -> Option<Self> {
        Some(match v {
            1 => Self::ProfilePosition,
            3 => Self::ProfileVelocity,
            6 => Self::Homing,
            8 => Self::CyclicPosition,
            9 => Self::CyclicVelocity,
            10 => Self::CyclicTorque,
            _ => return None,
        })
    }
}

/// States of the power drive system (CiA 402 figure "state machine").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum State {
    /// Low-level power on, drive initialising; no command accepted.
    NotReadyToSwitchOn,
    /// Initialised; high voltage may be off; power stage off.
    SwitchOnDisabled,
    /// Waiting for switch on; power stage off.
    ReadyToSwitchOn,
    /// High voltage on; power stage on but no torque.
    SwitchedOn,
    /// The drive follows its target.
    OperationEnabled,
    /// Stopping by the quick stop ramp.
    QuickStopActive,
    /// A fault occurred; the drive reacts (brakes, ramps).
    FaultReactionActive,
    /// Faulted; the power stage is off until a fault reset.
    Fault,
}

/// Statusword bits (0x6041).
pub mod sw {
    /// Ready to switch on.
    pub const READY: u16 = 1 << 0;
    /// Switched on.
    pub const SWITCHED_ON: u16 = 1 << 1;
    /// Operation enabled.
    pub const OPERATION_ENABLED: u16 = 1 << 2;
    /// Fault.
    pub const FAULT: u16 = 1 << 3;
    /// Voltage enabled.
    pub const VOLTAGE: u16 = 1 << 4;
    /// Quick stop (active low: 0 while a quick stop is active).
    pub const QUICK_STOP: u16 = 1 << 5;
    /// Switch on disabled.
    pub const SWITCH_ON_DISABLED: u16 = 1 << 6;
    /// Warning.
    pub const WARNING: u16 = 1 << 7;
    /// Remote: the controlword is obeyed.
    pub const REMOTE: u16 = 1 << 9;
    /// Target reached.
    pub const TARGET_REACHED: u16 = 1 << 10;
    /// Internal limit active (a current or torque limit saturates).
    pub const INTERNAL_LIMIT: u16 = 1 << 11;
    /// CSP/CSV: the drive follows the target (bit 12).
    pub const FOLLOWING: u16 = 1 << 12;
}

impl State {
    /// The state a statusword shows (CiA 402 table "state coding"); `None` for a pattern no
    /// state has.
    pub const fn from_statusword(s: u16) -> Option<Self> {
        Some(if s & 0x4F == 0x00 {
            Self::NotReadyToSwitchOn
        } else if s & 0x4F == 0x40 {
            Self::SwitchOnDisabled
        } else if s & 0x6F == 0x21 {
            Self::ReadyToSwitchOn
        } else if s & 0x6F == 0x23 {
            Self::SwitchedOn
        } else if s & 0x6F == 0x27 {
            Self::OperationEnabled
        } else if s & 0x6F == 0x07 {
            Self::QuickStopActive
        } else if s & 0x4F == 0x0F {
            Self::FaultReactionActive
        } else if s & 0x4F == 0x08 {
            Self::Fault
        } else {
            return None;
        })
    }

    /// The state bits of the statusword (bits 0-3, 5, 6); bit 4 (voltage) is the caller's.
    pub const fn statusword_bits(self) -> u16 {
        match self {
            Self::NotReadyToSwitchOn => 0x00,
            Self::SwitchOnDisabled => 0x40,
            Self::ReadyToSwitchOn => 0x21,
            Self::SwitchedOn => 0x23,
            Self::OperationEnabled => 0x27,
            Self::QuickStopActive => 0x07,
            Self::FaultReactionActive => 0x0F,
            Self::Fault => 0x08,
        }
    }

    /// Whether the power stage drives the motor in this state.
    pub const fn power_on(self) -> bool {
        matches!(
            self,
            Self::OperationEnabled | Self::QuickStopActive | Self::FaultReactionActive
        )
    }
}

/// Device control commands (CiA 402 table "command coding"), bits 0-3 and 7 of the controlword.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// Shutdown: to ready to switch on (transitions 2, 6, 8).
    Shutdown,
    /// Switch on: to switched on (3); also "disable operation" from operation enabled (5).
    SwitchOn,
    /// Switch on and enable operation (3 + 4), or enable operation (4, 16).
    EnableOperation,
    /// Disable voltage: to switch on disabled (7, 9, 10, 12).
    DisableVoltage,
    /// Quick stop (7, 10, 11).
    QuickStop,
    /// Fault reset: the rising edge of bit 7 (15).
    FaultReset,
}

/// Controlword bits (0x6040).
pub mod cw {
    /// Switch on.
    pub const SWITCH_ON: u16 = 1 << 0;
    /// Enable voltage.
    pub const ENABLE_VOLTAGE: u16 = 1 << 1;
    /// Quick stop (active low).
    pub const QUICK_STOP: u16 = 1 << 2;
    /// Enable operation.
    pub const ENABLE_OPERATION: u16 = 1 << 3;
    /// Fault reset (on the rising edge).
    pub const FAULT_RESET: u16 = 1 << 7;
    /// Halt.
    pub const HALT: u16 = 1 << 8;
}

impl Command {
    /// The controlword that sends this command.
    pub const fn controlword(self) -> u16 {
        match self {
            Self::Shutdown => 0x06,
            Self::SwitchOn => 0x07,
            Self::EnableOperation => 0x0F,
            Self::DisableVoltage => 0x00,
            Self::QuickStop => 0x02,
            Self::FaultReset => 0x80,
        }
    }

    /// The command a controlword carries (fault reset is an edge: the device checks it itself).
    pub const fn from_controlword(c: u16) -> Self {
        if c & cw::FAULT_RESET != 0 {
            Self::FaultReset
        } else if c & cw::ENABLE_VOLTAGE == 0 {
            Self::DisableVoltage
        } else if c & cw::QUICK_STOP == 0 {
            Self::QuickStop
        } else if c & cw::SWITCH_ON == 0 {
            Self::Shutdown
        } else if c & cw::ENABLE_OPERATION == 0 {
            Self::SwitchOn
        } else {
            Self::EnableOperation
        }
    }
}

/// The command a client sends next to bring a drive in `state` to operation enabled: the
/// enable sequence shutdown -> switch on -> enable operation (CiA 402 transitions 2, 3, 4).
/// A faulted drive is not reset here: a fault reset is the safety task's decision.
pub const fn next_enable_command(state: State) -> Command {
    match state {
        State::SwitchOnDisabled => Command::Shutdown,
        State::ReadyToSwitchOn => Command::SwitchOn,
        State::SwitchedOn | State::OperationEnabled => Command::EnableOperation,
        // Let the quick stop finish (option codes 1-3 end in switch on disabled).
        State::QuickStopActive => Command::QuickStop,
        State::NotReadyToSwitchOn | State::FaultReactionActive | State::Fault => {
            Command::DisableVoltage
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statuswords_decode_and_commands_round_trip() {
        let all = [
            State::NotReadyToSwitchOn,
            State::SwitchOnDisabled,
            State::ReadyToSwitchOn,
            State::SwitchedOn,
            State::OperationEnabled,
            State::QuickStopActive,
            State::FaultReactionActive,
            State::Fault,
        ];
        for s in all {
            // With voltage, remote and other bits set, the state still decodes.
            let word = s.statusword_bits() | sw::VOLTAGE | sw::REMOTE | sw::TARGET_REACHED;
            assert_eq!(State::from_statusword(word), Some(s), "{s:?}");
        }
        // Drives in the field: 0x0250 switch on disabled, 0x0231 ready, 0x0237 enabled, 0x0218 fault.
        assert_eq!(
            State::from_statusword(0x0250),
            Some(State::SwitchOnDisabled)
        );
        assert_eq!(State::from_statusword(0x0231), Some(State::ReadyToSwitchOn));
        assert_eq!(
            State::from_statusword(0x0237),
            Some(State::OperationEnabled)
        );
        assert_eq!(State::from_statusword(0x0218), Some(State::Fault));
        assert_eq!(State::from_statusword(0x0001), None);
        for c in [
            Command::Shutdown,
            Command::SwitchOn,
            Command::EnableOperation,
            Command::DisableVoltage,
            Command::QuickStop,
            Command::FaultReset,
        ] {
            assert_eq!(Command::from_controlword(c.controlword()), c);
        }
        assert_eq!(Mode::from_i8(9), Some(Mode::CyclicVelocity));
        assert_eq!(Mode::from_i8(2), None);
    }
}
