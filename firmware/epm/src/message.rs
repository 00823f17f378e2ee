//! The protocol's messages and their byte layouts (`PROTOCOL.md`).
//!
//! Every message is at most [`MAX_MESSAGE`] = 8 bytes, so that each fits the data field of one
//! classic CAN frame unchanged; on the UART [`crate::frame`] adds a CRC-16 and COBS framing.
//! Byte 0 is the type (commands 0x01..=0x07, replies 0x81..=0x87), byte 1 the sequence number
//! the host chose (replies echo it); multi-byte values are little-endian. Lengths are exact: a
//! message of a known type with a byte too many or too few is refused, not guessed at.

use heapless::Vec;

use crate::driver::MagnetState;
use crate::faults::Faults;
use crate::io::Polarity;

/// The longest message, bytes: one classic CAN frame's data field.
pub const MAX_MESSAGE: usize = 8;

/// A message's bytes.
pub type MessageBytes = Vec<u8, MAX_MESSAGE>;

/// A command from the host (the onboard driver) to the board.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// 0x01: report status; the board answers with [`Reply::Status`], [`Reply::Energy`],
    /// [`Reply::Counters`] and [`Reply::LastPulse`].
    Status {
        /// Sequence number.
        seq: u8,
    },
    /// 0x02: enable (1) or disable (0) the charger.
    SetCharging {
        /// Sequence number.
        seq: u8,
        /// Charger on.
        on: bool,
    },
    /// 0x03 (magnetize) or 0x04 (demagnetize): fire a pulse.
    Pulse {
        /// Sequence number.
        seq: u8,
        /// Which way.
        polarity: Polarity,
    },
    /// 0x05: clear the latched faults (refused while a cause is still present).
    ClearFaults {
        /// Sequence number.
        seq: u8,
    },
    /// 0x06: set a configuration parameter.
    SetParam {
        /// Sequence number.
        seq: u8,
        /// Parameter id ([`crate::Param`]); unknown ids are refused by the board, not the decoder.
        param: u8,
        /// New value.
        value: u32,
    },
    /// 0x07: read a configuration parameter; answered with [`Reply::ParamValue`].
    GetParam {
        /// Sequence number.
        seq: u8,
        /// Parameter id.
        param: u8,
    },
}

/// Why the board refused a command (the reason byte of [`Reply::Nack`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Refusal {
    /// The capacitor is below the ready voltage.
    NotCharged = 1,
    /// Less than the minimum interval since the last pulse ended.
    TooSoon = 2,
    /// The duty limit (coil heat) would be exceeded.
    Duty = 3,
    /// A fault is latched (the detail byte holds the fault bits).
    Faulted = 4,
    /// A pulse is in progress.
    Busy = 5,
    /// The command's type or length is not known (the detail byte holds the length).
    BadCommand = 6,
    /// The parameter id is not known or not writable (the detail byte holds it).
    BadParam = 7,
    /// The value or the configuration it makes is invalid (the detail byte names the parameter).
    BadValue = 8,
    /// A fault cannot be cleared while its cause is present (the detail byte holds the faults
    /// that stay).
    Unsafe = 9,
}

impl Refusal {
    /// The refusal of a reason byte.
    pub const fn from_u8(v: u8) -> Option<Self> {
        Some(match v {
            1 => Self::NotCharged,
            2 => Self::TooSoon,
            3 => Self::Duty,
            4 => Self::Faulted,
            5 => Self::Busy,
            6 => Self::BadCommand,
            7 => Self::BadParam,
            8 => Self::BadValue,
            9 => Self::Unsafe,
            _ => return None,
        })
    }
}

/// Bits of [`Reply::Status`]'s flags byte.
pub mod flags {
    /// A pulse is in progress.
    pub const PULSING: u8 = 1 << 0;
    /// The host has enabled charging.
    pub const CHARGE_ENABLED: u8 = 1 << 1;
    /// The capacitor is at or above the ready voltage.
    pub const READY: u8 = 1 << 2;
    /// The charger is on now (enabled, no fault, no pulse).
    pub const CHARGER_ON: u8 = 1 << 3;
}

/// A reply or telemetry message from the board.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reply {
    /// 0x81: the command of type `command` was accepted.
    Ack {
        /// The command's sequence number.
        seq: u8,
        /// The command's type byte.
        command: u8,
    },
    /// 0x82: the command was refused.
    Nack {
        /// The command's sequence number.
        seq: u8,
        /// The command's type byte.
        command: u8,
        /// Why.
        reason: Refusal,
        /// More about why (see [`Refusal`]).
        detail: u8,
    },
    /// 0x83: the magnet and the power stage.
    Status {
        /// The request's sequence number.
        seq: u8,
        /// The magnet's state.
        magnet: MagnetState,
        /// [`flags`].
        flags: u8,
        /// Latched faults.
        faults: Faults,
        /// Capacitor voltage, mV.
        capacitor_mv: u16,
        /// The last refusal's reason byte (0: none since power-up).
        last_refusal: u8,
    },
    /// 0x84: pulse energy accounting.
    Energy {
        /// The request's sequence number.
        seq: u8,
        /// Energy of every pulse since power-up, mJ.
        total_mj: u32,
        /// Energy of the last pulse, mJ.
        last_mj: u16,
    },
    /// 0x85: counters.
    Counters {
        /// The request's sequence number.
        seq: u8,
        /// Pulses fired since power-up (completed or cut short).
        pulses: u32,
        /// Frames that arrived damaged (COBS, CRC, length) since power-up, saturating.
        bad_frames: u16,
    },
    /// 0x86: the last pulse and the coil's heat.
    LastPulse {
        /// The request's sequence number.
        seq: u8,
        /// Width the bridge was on, µs.
        width_us: u16,
        /// Peak coil current, units of 10 mA.
        peak_10ma: u16,
        /// Coil heat as thousandths of the duty limit.
        heat_permille: u16,
    },
    /// 0x87: a parameter's value.
    ParamValue {
        /// The request's sequence number.
        seq: u8,
        /// Parameter id.
        param: u8,
        /// Value.
        value: u32,
    },
}

/// Why bytes do not decode to a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MessageError {
    /// No bytes.
    Empty,
    /// A type byte no message has.
    UnknownType(u8),
    /// A known type with the wrong length.
    BadLength {
        /// The type byte.
        kind: u8,
        /// The length that arrived.
        len: u8,
    },
    /// A field holds a value it cannot hold (a flag byte that is not 0 or 1, an unknown state).
    BadField {
        /// The type byte.
        kind: u8,
    },
}

fn u16_at(b: &[u8], i: usize) -> u16 {
    u16::from_le_bytes([b[i], b[i + 1]])
}

fn u32_at(b: &[u8], i: usize) -> u32 {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]])
}

/// Builds a message from its parts; every layout is ≤ 8 bytes, so pushes cannot fail.
fn bytes(parts: &[&[u8]]) -> MessageBytes {
    let mut v = MessageBytes::new();
    for p in parts {
        // Layouts are fixed and short (checked by `every_message_fits_a_can_frame`).
        let _ = v.extend_from_slice(p);
    }
    v
}

/// Checks the length of a message of type `kind`.
fn expect_len(b: &[u8], len: usize) -> Result<(), MessageError> {
    if b.len() == len {
        Ok(())
    } else {
        Err(MessageError::BadLength {
            kind: b[0],
            len: b.len().min(255) as u8,
        })
    }
}

impl Command {
    /// The type byte.
    pub const fn kind(&self) -> u8 {
        match self {
            Self::Status { .. } => 0x01,
            Self::SetCharging { .. } => 0x02,
            Self::Pulse {
                polarity: Polarity::Magnetize,
                ..
            } => 0x03,
            Self::Pulse {
                polarity: Polarity::Demagnetize,
                ..
            } => 0x04,
            Self::ClearFaults { .. } => 0x05,
            Self::SetParam { .. } => 0x06,
            Self::GetParam { .. } => 0x07,
        }
    }

    /// The sequence number.
    pub const fn seq(&self) -> u8 {
        match *self {
            Self::Status { seq }
            | Self::SetCharging { seq, .. }
            | Self::Pulse { seq, .. }
            | Self::ClearFaults { seq }
            | Self::SetParam { seq, .. }
            | Self::GetParam { seq, .. } => seq,
        }
    }

    /// The message's bytes.
    pub fn encode(&self) -> MessageBytes {
        let head = [self.kind(), self.seq()];
        match *self {
            Self::Status { .. } | Self::Pulse { .. } | Self::ClearFaults { .. } => bytes(&[&head]),
            Self::SetCharging { on, .. } => bytes(&[&head, &[u8::from(on)]]),
            Self::SetParam { param, value, .. } => bytes(&[&head, &[param], &value.to_le_bytes()]),
            Self::GetParam { param, .. } => bytes(&[&head, &[param]]),
        }
    }

    /// Decodes a message's bytes.
    pub fn decode(b: &[u8]) -> Result<Self, MessageError> {
        let kind = *b.first().ok_or(MessageError::Empty)?;
        let len = match kind {
            0x01 | 0x03 | 0x04 | 0x05 => 2,
            0x02 | 0x07 => 3,
            0x06 => 7,
            other => return Err(MessageError::UnknownType(other)),
        };
        expect_len(b, len)?;
        let seq = b[1];
        Ok(match kind {
            0x01 => Self::Status { seq },
            0x02 => Self::SetCharging {
                seq,
                on: match b[2] {
                    0 => false,
                    1 => true,
                    _ => return Err(MessageError::BadField { kind }),
                },
            },
            0x03 => Self::Pulse {
                seq,
                polarity: Polarity::Magnetize,
            },
            0x04 => Self::Pulse {
                seq,
                polarity: Polarity::Demagnetize,
            },
            0x05 => Self::ClearFaults { seq },
            0x06 => Self::SetParam {
                seq,
                param: b[2],
                value: u32_at(b, 3),
            },
            _ => Self::GetParam { seq, param: b[2] },
        })
    }
}

impl Reply {
    /// The type byte.
    pub const fn kind(&self) -> u8 {
        match self {
            Self::Ack { .. } => 0x81,
            Self::Nack { .. } => 0x82,
            Self::Status { .. } => 0x83,
            Self::Energy { .. } => 0x84,
            Self::Counters { .. } => 0x85,
            Self::LastPulse { .. } => 0x86,
            Self::ParamValue { .. } => 0x87,
        }
    }

    /// The sequence number of the command it answers.
    pub const fn seq(&self) -> u8 {
        match *self {
            Self::Ack { seq, .. }
            | Self::Nack { seq, .. }
            | Self::Status { seq, .. }
            | Self::Energy { seq, .. }
            | Self::Counters { seq, .. }
            | Self::LastPulse { seq, .. }
            | Self::ParamValue { seq, .. } => seq,
        }
    }

    /// The message's bytes.
    pub fn encode(&self) -> MessageBytes {
        let head = [self.kind(), self.seq()];
        match *self {
            Self::Ack { command, .. } => bytes(&[&head, &[command]]),
            Self::Nack {
                command,
                reason,
                detail,
                ..
            } => bytes(&[&head, &[command, reason as u8, detail]]),
            Self::Status {
                magnet,
                flags,
                faults,
                capacitor_mv,
                last_refusal,
                ..
            } => bytes(&[
                &head,
                &[magnet as u8, flags, faults.0],
                &capacitor_mv.to_le_bytes(),
                &[last_refusal],
            ]),
            Self::Energy {
                total_mj, last_mj, ..
            } => bytes(&[&head, &total_mj.to_le_bytes(), &last_mj.to_le_bytes()]),
            Self::Counters {
                pulses, bad_frames, ..
            } => bytes(&[&head, &pulses.to_le_bytes(), &bad_frames.to_le_bytes()]),
            Self::LastPulse {
                width_us,
                peak_10ma,
                heat_permille,
                ..
            } => bytes(&[
                &head,
                &width_us.to_le_bytes(),
                &peak_10ma.to_le_bytes(),
                &heat_permille.to_le_bytes(),
            ]),
            Self::ParamValue { param, value, .. } => {
                bytes(&[&head, &[param], &value.to_le_bytes()])
            }
        }
    }

    /// Decodes a message's bytes.
    pub fn decode(b: &[u8]) -> Result<Self, MessageError> {
        let kind = *b.first().ok_or(MessageError::Empty)?;
        let len = match kind {
            0x81 => 3,
            0x82 => 5,
            0x83..=0x86 => 8,
            0x87 => 7,
            other => return Err(MessageError::UnknownType(other)),
        };
        expect_len(b, len)?;
        let seq = b[1];
        let bad = MessageError::BadField { kind };
        Ok(match kind {
            0x81 => Self::Ack { seq, command: b[2] },
            0x82 => Self::Nack {
                seq,
                command: b[2],
                reason: Refusal::from_u8(b[3]).ok_or(bad)?,
                detail: b[4],
            },
            0x83 => Self::Status {
                seq,
                magnet: MagnetState::from_u8(b[2]).ok_or(bad)?,
                flags: b[3],
                faults: Faults(b[4]),
                capacitor_mv: u16_at(b, 5),
                last_refusal: b[7],
            },
            0x84 => Self::Energy {
                seq,
                total_mj: u32_at(b, 2),
                last_mj: u16_at(b, 6),
            },
            0x85 => Self::Counters {
                seq,
                pulses: u32_at(b, 2),
                bad_frames: u16_at(b, 6),
            },
            0x86 => Self::LastPulse {
                seq,
                width_us: u16_at(b, 2),
                peak_10ma: u16_at(b, 4),
                heat_permille: u16_at(b, 6),
            },
            _ => Self::ParamValue {
                seq,
                param: b[2],
                value: u32_at(b, 3),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn every_command() -> [Command; 7] {
        [
            Command::Status { seq: 1 },
            Command::SetCharging { seq: 2, on: true },
            Command::Pulse {
                seq: 3,
                polarity: Polarity::Magnetize,
            },
            Command::Pulse {
                seq: 4,
                polarity: Polarity::Demagnetize,
            },
            Command::ClearFaults { seq: 5 },
            Command::SetParam {
                seq: 6,
                param: 1,
                value: 0xdead_beef,
            },
            Command::GetParam { seq: 7, param: 11 },
        ]
    }

    fn every_reply() -> [Reply; 7] {
        [
            Reply::Ack {
                seq: 1,
                command: 0x03,
            },
            Reply::Nack {
                seq: 2,
                command: 0x04,
                reason: Refusal::TooSoon,
                detail: 0,
            },
            Reply::Status {
                seq: 3,
                magnet: MagnetState::On,
                flags: flags::READY | flags::CHARGE_ENABLED,
                faults: Faults::BRIDGE,
                capacitor_mv: 14_999,
                last_refusal: 2,
            },
            Reply::Energy {
                seq: 4,
                total_mj: 123_456,
                last_mj: 2_630,
            },
            Reply::Counters {
                seq: 5,
                pulses: 70_000,
                bad_frames: 3,
            },
            Reply::LastPulse {
                seq: 6,
                width_us: 2_500,
                peak_10ma: 8_000,
                heat_permille: 99,
            },
            Reply::ParamValue {
                seq: 7,
                param: 11,
                value: 14_282,
            },
        ]
    }

    #[test]
    fn every_message_fits_a_can_frame_and_round_trips() {
        for c in every_command() {
            let b = c.encode();
            assert!(b.len() <= MAX_MESSAGE && b.len() >= 2, "{c:?}");
            assert_eq!(Command::decode(&b), Ok(c));
            assert_eq!(b[0], c.kind());
        }
        for r in every_reply() {
            let b = r.encode();
            assert!(b.len() <= MAX_MESSAGE && b.len() >= 2, "{r:?}");
            assert_eq!(Reply::decode(&b), Ok(r));
        }
    }

    #[test]
    fn lengths_types_and_fields_are_checked() {
        assert_eq!(Command::decode(&[]), Err(MessageError::Empty));
        assert_eq!(
            Command::decode(&[0x09, 0]),
            Err(MessageError::UnknownType(9))
        );
        assert_eq!(
            Command::decode(&[0x03, 0, 0]),
            Err(MessageError::BadLength { kind: 3, len: 3 })
        );
        assert_eq!(
            Command::decode(&[0x02, 0, 2]),
            Err(MessageError::BadField { kind: 2 })
        );
        // A reply is not a command and a command is not a reply.
        assert_eq!(
            Command::decode(&[0x81, 0, 3]),
            Err(MessageError::UnknownType(0x81))
        );
        assert_eq!(Reply::decode(&[0x01, 0]), Err(MessageError::UnknownType(1)));
        assert_eq!(
            Reply::decode(&[0x82, 0, 3, 0, 0]),
            Err(MessageError::BadField { kind: 0x82 })
        );
        assert_eq!(
            Reply::decode(&[0x83, 0, 7, 0, 0, 0, 0, 0]),
            Err(MessageError::BadField { kind: 0x83 })
        );
    }
}
