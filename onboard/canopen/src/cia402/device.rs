//! The drive's side of the CiA 402 state machine: controlword in, state and statusword out,
//! each change named by its transition number (CiA 402 figure "state machine", 0-16).

use super::{Command, State, cw, sw};

/// Quick stop option code 2 (0x605A): slow down on the quick stop ramp, then switch on disabled.
/// The default of most drives and ours.
pub const QUICK_STOP_RAMP_THEN_DISABLE: i16 = 2;
/// Quick stop option code 6: slow down on the quick stop ramp and stay in quick stop active.
pub const QUICK_STOP_RAMP_AND_STAY: i16 = 6;

/// A drive's state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cia402Device {
    state: State,
    last_cw: u16,
    quick_stop_option: i16,
}

impl Cia402Device {
    /// A drive just powered: not ready to switch on (transition 0).
    pub const fn new(quick_stop_option: i16) -> Self {
        Self {
            state: State::NotReadyToSwitchOn,
            last_cw: 0,
            quick_stop_option,
        }
    }

    /// The state.
    pub const fn state(&self) -> State {
        self.state
    }

    /// Changes the quick stop option code (a write to 0x605A).
    pub fn set_quick_stop_option(&mut self, code: i16) {
        self.quick_stop_option = code;
    }

    /// Self-test and initialisation done: switch on disabled (transition 1).
    pub fn initialised(&mut self) -> Option<u8> {
        self.go(State::NotReadyToSwitchOn, State::SwitchOnDisabled, 1)
    }

    fn go(&mut self, from: State, to: State, t: u8) -> Option<u8> {
        (self.state == from).then(|| {
            self.state = to;
            t
        })
    }

    /// A new controlword; the transition it caused, if any.
    pub fn on_controlword(&mut self, word: u16) -> Option<u8> {
        let rising_reset = word & cw::FAULT_RESET != 0 && self.last_cw & cw::FAULT_RESET == 0;
        self.last_cw = word;
        let cmd = Command::from_controlword(word);
        use Command as C;
        use State as S;
        let (to, t) = match (self.state, cmd) {
            (S::Fault, _) if rising_reset => (S::SwitchOnDisabled, 15),
            (S::SwitchOnDisabled, C::Shutdown) => (S::ReadyToSwitchOn, 2),
            (S::ReadyToSwitchOn, C::SwitchOn) => (S::SwitchedOn, 3),
            // "Switch on + enable operation" from ready: transitions 3 and 4 at once.
            (S::ReadyToSwitchOn, C::EnableOperation) => (S::OperationEnabled, 4),
            (S::ReadyToSwitchOn, C::DisableVoltage | C::QuickStop) => (S::SwitchOnDisabled, 7),
            (S::SwitchedOn, C::EnableOperation) => (S::OperationEnabled, 4),
            (S::SwitchedOn, C::Shutdown) => (S::ReadyToSwitchOn, 6),
            (S::SwitchedOn, C::DisableVoltage | C::QuickStop) => (S::SwitchOnDisabled, 10),
            (S::OperationEnabled, C::SwitchOn) => (S::SwitchedOn, 5),
            (S::OperationEnabled, C::Shutdown) => (S::ReadyToSwitchOn, 8),
            (S::OperationEnabled, C::DisableVoltage) => (S::SwitchOnDisabled, 9),
            (S::OperationEnabled, C::QuickStop) => (S::QuickStopActive, 11),
            (S::QuickStopActive, C::DisableVoltage) => (S::SwitchOnDisabled, 12),
            (S::QuickStopActive, C::EnableOperation)
                if (5..=8).contains(&self.quick_stop_option) =>
            {
                (S::OperationEnabled, 16)
            }
            _ => return None,
        };
        self.state = to;
        Some(t)
    }

    /// A fault occurred (over-current, lost heartbeat consumer...): fault reaction active
    /// (transition 13) from any state but the fault ones.
    pub fn fault(&mut self) -> Option<u8> {
        if matches!(self.state, State::Fault | State::FaultReactionActive) {
            return None;
        }
        self.state = State::FaultReactionActive;
        Some(13)
    }

    /// The fault reaction finished (the motor stopped): fault (transition 14).
    pub fn fault_reaction_done(&mut self) -> Option<u8> {
        self.go(State::FaultReactionActive, State::Fault, 14)
    }

    /// The quick stop ramp reached standstill: switch on disabled for option codes 0-3
    /// (transition 12), otherwise the drive stays in quick stop active.
    pub fn quick_stop_done(&mut self) -> Option<u8> {
        if (0..=3).contains(&self.quick_stop_option) {
            self.go(State::QuickStopActive, State::SwitchOnDisabled, 12)
        } else {
            None
        }
    }

    /// The statusword: the state's bits, voltage enabled, remote, and `extra` (target reached,
    /// internal limit, following).
    pub const fn statusword(&self, voltage: bool, extra: u16) -> u16 {
        let v = if voltage { sw::VOLTAGE } else { 0 };
        self.state.statusword_bits() | v | sw::REMOTE | extra
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cia402::next_enable_command;

    fn word(c: Command) -> u16 {
        c.controlword()
    }

    #[test]
    fn enable_sequence_and_every_way_back() {
        let mut d = Cia402Device::new(QUICK_STOP_RAMP_THEN_DISABLE);
        assert_eq!(
            d.on_controlword(word(Command::Shutdown)),
            None,
            "not ready ignores commands"
        );
        assert_eq!(d.initialised(), Some(1));
        // The client's enable sequence reaches operation enabled in three commands.
        let mut transitions = heapless::Vec::<u8, 4>::new();
        while d.state() != State::OperationEnabled {
            let t = d
                .on_controlword(word(next_enable_command(d.state())))
                .expect("a transition");
            transitions.push(t).expect("room");
        }
        assert_eq!(&transitions[..], &[2, 3, 4]);
        assert_eq!(d.on_controlword(word(Command::SwitchOn)), Some(5));
        assert_eq!(d.on_controlword(word(Command::Shutdown)), Some(6));
        assert_eq!(d.on_controlword(word(Command::DisableVoltage)), Some(7));
        d.on_controlword(word(Command::Shutdown));
        assert_eq!(d.on_controlword(word(Command::EnableOperation)), Some(4));
        assert_eq!(d.on_controlword(word(Command::Shutdown)), Some(8));
        d.on_controlword(word(Command::SwitchOn));
        assert_eq!(d.on_controlword(word(Command::QuickStop)), Some(10));
        d.on_controlword(word(Command::Shutdown));
        d.on_controlword(word(Command::EnableOperation));
        assert_eq!(d.on_controlword(word(Command::DisableVoltage)), Some(9));
    }

    #[test]
    fn quick_stop_and_fault_reset() {
        for option in [QUICK_STOP_RAMP_THEN_DISABLE, QUICK_STOP_RAMP_AND_STAY] {
            let mut d = Cia402Device::new(option);
            d.initialised();
            d.on_controlword(0x06);
            d.on_controlword(0x0F);
            assert_eq!(d.on_controlword(word(Command::QuickStop)), Some(11));
            assert_eq!(
                State::from_statusword(d.statusword(true, 0)),
                Some(State::QuickStopActive)
            );
            if option == QUICK_STOP_RAMP_THEN_DISABLE {
                assert_eq!(d.on_controlword(0x0F), None);
                assert_eq!(d.quick_stop_done(), Some(12));
                assert_eq!(d.state(), State::SwitchOnDisabled);
            } else {
                assert_eq!(d.quick_stop_done(), None);
                assert_eq!(d.on_controlword(0x0F), Some(16));
                d.on_controlword(0x02);
                assert_eq!(d.on_controlword(0x00), Some(12));
            }
        }
        let mut d = Cia402Device::new(QUICK_STOP_RAMP_THEN_DISABLE);
        d.initialised();
        d.on_controlword(0x06);
        d.on_controlword(0x0F);
        assert_eq!(d.fault(), Some(13));
        assert_eq!(d.fault(), None);
        assert_eq!(
            d.on_controlword(0x80),
            None,
            "no reset during the fault reaction"
        );
        assert_eq!(d.fault_reaction_done(), Some(14));
        assert_eq!(
            State::from_statusword(d.statusword(true, 0)),
            Some(State::Fault)
        );
        // Bit 7 still high from before: no rising edge, no reset.
        assert_eq!(d.on_controlword(0x80), None);
        assert_eq!(d.on_controlword(0x00), None);
        assert_eq!(d.on_controlword(0x80), Some(15));
        assert_eq!(d.state(), State::SwitchOnDisabled);
    }
}
