//! Why a robot is held in its safe state: every reason, its bit and its name, in one place.
//!
//! The reasons travel as a bit set (`RobotState::safe_state`, telemetry, records); every log line
//! and report prints them by name through [`SafeReasons`]'s `Display`.

use serde::{Deserialize, Serialize};

/// One reason for the safe state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum SafeReason {
    /// The pose estimate is stale: no fresh, finite odometry or measurement within its timeout.
    Odometry = 0,
    /// The planner has not answered within its timeout.
    PlannerLost = 1,
    /// Cycles overran their period too many times in a row.
    Overrun = 2,
    /// The planner found no path to the goal.
    NoPath = 3,
    /// A device rejected its command.
    DeviceFault = 4,
    /// The setpoint feed did not deliver this period's setpoints.
    SetpointFeed = 5,
    /// A setpoint held non-finite numbers.
    BadSetpoint = 6,
    /// A task could not compute its outputs; its safe output was used.
    TaskFault = 7,
    /// A device's link is lost: a CAN bus-off, a drive's heartbeat or PDOs missing, a reboot.
    LinkLost = 8,
    /// A drive reports a fault of its own (an EMCY such as over-current).
    DriveFault = 9,
    /// A device's bus carries too many corrupted frames to be trusted.
    BusErrors = 10,
    /// An arm joint fell silent (its heartbeat or its TPDOs stopped).
    ArmJointLost = 11,
    /// An arm joint is faulted or not enabled.
    ArmJointFault = 12,
    /// The force sensor fell silent or reports a fault.
    ForceSensorLost = 13,
    /// Too many destroyed frames on the arm's bus.
    ArmBusErrors = 14,
    /// An arm joint's torque passed its limit.
    ArmTorqueLimit = 15,
    /// The operator's commands stopped arriving (a teleoperated robot: the station or its link
    /// is gone).
    OperatorLost = 16,
}

impl SafeReason {
    /// Every reason, in bit order.
    pub const ALL: [Self; 17] = [
        Self::Odometry,
        Self::PlannerLost,
        Self::Overrun,
        Self::NoPath,
        Self::DeviceFault,
        Self::SetpointFeed,
        Self::BadSetpoint,
        Self::TaskFault,
        Self::LinkLost,
        Self::DriveFault,
        Self::BusErrors,
        Self::ArmJointLost,
        Self::ArmJointFault,
        Self::ForceSensorLost,
        Self::ArmBusErrors,
        Self::ArmTorqueLimit,
        Self::OperatorLost,
    ];

    /// The reason's bit in a [`SafeReasons`] set.
    pub const fn bit(self) -> u32 {
        1 << self as u8
    }

    /// The reason's name in logs and reports.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Odometry => "odometry stale",
            Self::PlannerLost => "planner lost",
            Self::Overrun => "repeated overruns",
            Self::NoPath => "no path",
            Self::DeviceFault => "device fault",
            Self::SetpointFeed => "setpoint feed starved",
            Self::BadSetpoint => "bad setpoint",
            Self::TaskFault => "task fault",
            Self::LinkLost => "device link lost",
            Self::DriveFault => "drive fault",
            Self::BusErrors => "bus errors",
            Self::ArmJointLost => "arm joint lost",
            Self::ArmJointFault => "arm joint fault",
            Self::ForceSensorLost => "force sensor lost",
            Self::ArmBusErrors => "arm bus errors",
            Self::ArmTorqueLimit => "arm torque limit",
            Self::OperatorLost => "operator lost",
        }
    }
}

/// A set of safe-state reasons; empty when the robot moves normally.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SafeReasons(pub u32);

impl SafeReasons {
    /// No reason.
    pub const NONE: Self = Self(0);

    /// True when no reason holds.
    pub const fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// True when `r` holds.
    pub const fn contains(self, r: SafeReason) -> bool {
        self.0 & r.bit() != 0
    }

    /// Adds `r`.
    pub fn insert(&mut self, r: SafeReason) {
        self.0 |= r.bit();
    }

    /// The reasons that hold, in bit order.
    pub fn iter(self) -> impl Iterator<Item = SafeReason> {
        SafeReason::ALL
            .into_iter()
            .filter(move |r| self.contains(*r))
    }
}

impl From<SafeReason> for SafeReasons {
    fn from(r: SafeReason) -> Self {
        Self(r.bit())
    }
}

impl core::fmt::Display for SafeReasons {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.is_empty() {
            return f.write_str("none");
        }
        let mut first = true;
        for r in self.iter() {
            if !first {
                f.write_str(", ")?;
            }
            f.write_str(r.name())?;
            first = false;
        }
        let unknown = self.0 & !SafeReason::ALL.iter().fold(0, |a, r| a | r.bit());
        if unknown != 0 {
            write!(
                f,
                "{}unknown bits {unknown:#x}",
                if first { "" } else { ", " }
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_print_by_name_in_bit_order() {
        let mut r = SafeReasons::NONE;
        assert_eq!(r.to_string(), "none");
        r.insert(SafeReason::NoPath);
        r.insert(SafeReason::Odometry);
        assert_eq!(r.to_string(), "odometry stale, no path");
        assert_eq!(SafeReasons(1 << 30).to_string(), "unknown bits 0x40000000");
        let bits: Vec<u32> = SafeReason::ALL.iter().map(|r| r.bit()).collect();
        assert_eq!(
            bits,
            (0..SafeReason::ALL.len())
                .map(|i| 1 << i)
                .collect::<Vec<_>>()
        );
    }
}
