//! NMT: node control commands and the NMT state machine of a node (CiA 301 §7.2.8.3, §7.3.2).

use hal::can::CanFrame;

use crate::cob::{self, NodeId};

/// An NMT node-control command (CiA 301 §7.2.8.3.1, the command specifier byte).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum NmtCommand {
    /// Start remote node: to operational.
    Start = 0x01,
    /// Stop remote node: to stopped.
    Stop = 0x02,
    /// Enter pre-operational.
    EnterPreOperational = 0x80,
    /// Reset node (application and communication).
    ResetNode = 0x81,
    /// Reset communication.
    ResetCommunication = 0x82,
}

impl NmtCommand {
    /// The command of a command-specifier byte.
    pub const fn from_u8(v: u8) -> Option<Self> {
        Some(match v {
            0x01 => Self::Start,
            0x02 => Self::Stop,
            0x80 => Self::EnterPreOperational,
            0x81 => Self::ResetNode,
            0x82 => Self::ResetCommunication,
            _ => return None,
        })
    }

    /// The frame that sends this command to `node` (`None`: every node).
    pub fn frame(self, node: Option<NodeId>) -> CanFrame {
        let data = [self as u8, node.map_or(0, NodeId::get)];
        CanFrame::standard(cob::NMT, &data).unwrap_or_default()
    }

    /// Decodes an NMT frame's data: the command and its addressee (0 = all nodes).
    pub fn decode(data: &[u8]) -> Option<(Self, u8)> {
        match data {
            [cs, node, ..] => Some((Self::from_u8(*cs)?, *node)),
            _ => None,
        }
    }
}

/// The NMT state of a node as its heartbeat reports it (CiA 301 §7.2.8.3.2.1, table 54).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum NmtState {
    /// Boot-up (sent once, after initialisation).
    BootUp = 0x00,
    /// Stopped.
    Stopped = 0x04,
    /// Operational: PDOs run.
    Operational = 0x05,
    /// Pre-operational: SDO only, no PDOs.
    PreOperational = 0x7F,
}

impl NmtState {
    /// The state of a heartbeat byte (the toggle bit 7 of node guarding is ignored).
    pub const fn from_u8(v: u8) -> Option<Self> {
        Some(match v & 0x7F {
            0x00 => Self::BootUp,
            0x04 => Self::Stopped,
            0x05 => Self::Operational,
            0x7F => Self::PreOperational,
            _ => return None,
        })
    }
}

/// What a node must do after an NMT command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NmtAction {
    /// Nothing beyond the state change.
    None,
    /// Reset the application and communication objects, then boot up.
    ResetNode,
    /// Reset the communication objects, then boot up.
    ResetCommunication,
}

/// The NMT state machine of one node (CiA 301 figure 48).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NmtMachine {
    id: NodeId,
    state: NmtState,
}

impl NmtMachine {
    /// A node that has just initialised: pre-operational after its boot-up message.
    pub const fn new(id: NodeId) -> Self {
        Self {
            id,
            state: NmtState::PreOperational,
        }
    }

    /// The current state.
    pub const fn state(&self) -> NmtState {
        self.state
    }

    /// Applies an NMT frame's data when it addresses this node (or all nodes).
    pub fn on_command(&mut self, data: &[u8]) -> NmtAction {
        let Some((cmd, node)) = NmtCommand::decode(data) else {
            return NmtAction::None;
        };
        if node != 0 && node != self.id.get() {
            return NmtAction::None;
        }
        match cmd {
            NmtCommand::Start => self.state = NmtState::Operational,
            NmtCommand::Stop => self.state = NmtState::Stopped,
            NmtCommand::EnterPreOperational => self.state = NmtState::PreOperational,
            NmtCommand::ResetNode => {
                self.state = NmtState::PreOperational;
                return NmtAction::ResetNode;
            }
            NmtCommand::ResetCommunication => {
                self.state = NmtState::PreOperational;
                return NmtAction::ResetCommunication;
            }
        }
        NmtAction::None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_round_trip_and_drive_the_state_machine() {
        let n = NodeId::new(3).expect("valid");
        let mut m = NmtMachine::new(n);
        for cmd in [
            NmtCommand::Start,
            NmtCommand::Stop,
            NmtCommand::EnterPreOperational,
        ] {
            let f = cmd.frame(Some(n));
            assert_eq!(NmtCommand::decode(f.data8()), Some((cmd, 3)));
        }
        assert_eq!(
            m.on_command(NmtCommand::Start.frame(Some(n)).data8()),
            NmtAction::None
        );
        assert_eq!(m.state(), NmtState::Operational);
        // Addressed to another node: ignored; to all: applied.
        let other = NodeId::new(4).expect("valid");
        m.on_command(NmtCommand::Stop.frame(Some(other)).data8());
        assert_eq!(m.state(), NmtState::Operational);
        m.on_command(NmtCommand::Stop.frame(None).data8());
        assert_eq!(m.state(), NmtState::Stopped);
        let a = m.on_command(NmtCommand::ResetCommunication.frame(None).data8());
        assert_eq!(
            (a, m.state()),
            (NmtAction::ResetCommunication, NmtState::PreOperational)
        );
        assert_eq!(m.on_command(&[0x33, 0]), NmtAction::None);
        assert_eq!(NmtState::from_u8(0x85), Some(NmtState::Operational));
        assert_eq!(NmtState::from_u8(0x01), None);
    }
}
