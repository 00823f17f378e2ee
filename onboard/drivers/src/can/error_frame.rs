//! SocketCAN error frames (linux/can/error.h) decoded into what generic code acts on: the
//! `embedded-can` kind of a protocol error, error passive, bus-off, restarted, and the error
//! counters. Pure and allocation-free (the `socketcan` crate's own decoder collects causes in a
//! `SmallVec`), so it runs inside a cycle and is fuzzed.

use hal::can::{BusState, CanErrorKind, CanFault};

/// The error-frame flag of a SocketCAN `can_id`.
pub const CAN_ERR_FLAG: u32 = 0x2000_0000;

/// Error classes (bits of `can_id`).
pub mod class {
    /// TX timeout (by netdevice driver).
    pub const TX_TIMEOUT: u32 = 0x001;
    /// Lost arbitration (data[0]: the bit).
    pub const LOST_ARBITRATION: u32 = 0x002;
    /// Controller problems (data[1]).
    pub const CONTROLLER: u32 = 0x004;
    /// Protocol violations (data[2], data[3]).
    pub const PROTOCOL: u32 = 0x008;
    /// Transceiver status (data[4]).
    pub const TRANSCEIVER: u32 = 0x010;
    /// Received no ACK on transmission.
    pub const NO_ACK: u32 = 0x020;
    /// Bus off.
    pub const BUS_OFF: u32 = 0x040;
    /// Bus error (may flood).
    pub const BUS_ERROR: u32 = 0x080;
    /// Controller restarted.
    pub const RESTARTED: u32 = 0x100;
    /// TX error counter in data[6], RX in data[7].
    pub const COUNTERS: u32 = 0x200;
}

/// Controller status bits (data[1]).
mod ctrl {
    pub const RX_OVERFLOW: u8 = 0x01;
    pub const TX_OVERFLOW: u8 = 0x02;
    pub const RX_WARNING: u8 = 0x04;
    pub const TX_WARNING: u8 = 0x08;
    pub const RX_PASSIVE: u8 = 0x10;
    pub const TX_PASSIVE: u8 = 0x20;
    pub const ACTIVE: u8 = 0x40;
}

/// Protocol violation bits (data[2]) and the CRC locations (data[3]).
mod prot {
    pub const BIT: u8 = 0x01;
    pub const FORM: u8 = 0x02;
    pub const STUFF: u8 = 0x04;
    pub const BIT0: u8 = 0x08;
    pub const BIT1: u8 = 0x10;
    pub const LOC_CRC_SEQ: u8 = 0x08;
    pub const LOC_CRC_DEL: u8 = 0x18;
    pub const LOC_ACK: u8 = 0x19;
    pub const LOC_ACK_DEL: u8 = 0x1B;
}

/// What one error frame says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ErrorReport {
    /// The error classes ([`class`] bits).
    pub classes: u32,
    /// The most severe fault the frame reports.
    pub fault: CanFault,
    /// The controller state it reports, if it reports one.
    pub state: Option<BusState>,
    /// Transmit and receive error counters, if reported.
    pub counters: Option<(u8, u8)>,
}

/// Decodes an error frame's `can_id` (with or without [`CAN_ERR_FLAG`]) and data (8 bytes;
/// shorter data reads as zeros).
pub fn decode(can_id: u32, data: &[u8]) -> ErrorReport {
    let mut d = [0u8; 8];
    let n = data.len().min(8);
    d[..n].copy_from_slice(&data[..n]);
    let classes = can_id & 0x1FFF_FFFF & !CAN_ERR_FLAG;
    let has = |c: u32| classes & c != 0;
    let c = d[1];
    let state = if has(class::BUS_OFF) {
        Some(BusState::BusOff)
    } else if has(class::CONTROLLER) && c & (ctrl::RX_PASSIVE | ctrl::TX_PASSIVE) != 0 {
        Some(BusState::ErrorPassive)
    } else if has(class::CONTROLLER) && c & (ctrl::RX_WARNING | ctrl::TX_WARNING) != 0 {
        Some(BusState::ErrorWarning)
    } else if has(class::RESTARTED) || (has(class::CONTROLLER) && c & ctrl::ACTIVE != 0) {
        Some(BusState::ErrorActive)
    } else {
        None
    };
    let protocol = || {
        let (kind, loc) = (d[2], d[3]);
        if kind & prot::STUFF != 0 {
            CanErrorKind::Stuff
        } else if kind & prot::FORM != 0 {
            CanErrorKind::Form
        } else if kind & (prot::BIT | prot::BIT0 | prot::BIT1) != 0 {
            CanErrorKind::Bit
        } else if matches!(loc, prot::LOC_CRC_SEQ | prot::LOC_CRC_DEL) {
            CanErrorKind::Crc
        } else if matches!(loc, prot::LOC_ACK | prot::LOC_ACK_DEL) {
            CanErrorKind::Acknowledge
        } else {
            CanErrorKind::Other
        }
    };
    let fault = if has(class::BUS_OFF) {
        CanFault::BusOff
    } else if has(class::RESTARTED) {
        CanFault::Restarted
    } else if state == Some(BusState::ErrorPassive) {
        CanFault::ErrorPassive
    } else if has(class::PROTOCOL) {
        CanFault::Bus(protocol())
    } else if has(class::NO_ACK) {
        CanFault::Bus(CanErrorKind::Acknowledge)
    } else if has(class::CONTROLLER) && c & (ctrl::RX_OVERFLOW | ctrl::TX_OVERFLOW) != 0 {
        CanFault::Bus(CanErrorKind::Overrun)
    } else if has(class::TX_TIMEOUT) {
        CanFault::TxTimeout
    } else if has(class::TRANSCEIVER) {
        CanFault::Transceiver
    } else {
        CanFault::Bus(CanErrorKind::Other)
    };
    ErrorReport {
        classes,
        fault,
        state,
        counters: has(class::COUNTERS).then_some((d[6], d[7])),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classes_decode_to_faults_and_states() {
        let r = decode(CAN_ERR_FLAG | class::BUS_OFF, &[]);
        assert_eq!(
            (r.fault, r.state),
            (CanFault::BusOff, Some(BusState::BusOff))
        );
        let r = decode(
            CAN_ERR_FLAG | class::CONTROLLER | class::COUNTERS,
            &[0, ctrl::TX_PASSIVE, 0, 0, 0, 0, 130, 4],
        );
        assert_eq!(
            (r.fault, r.state, r.counters),
            (
                CanFault::ErrorPassive,
                Some(BusState::ErrorPassive),
                Some((130, 4))
            )
        );
        let r = decode(
            class::PROTOCOL | class::BUS_ERROR,
            &[0, 0, 0, prot::LOC_CRC_SEQ],
        );
        assert_eq!(r.fault, CanFault::Bus(CanErrorKind::Crc));
        assert_eq!(
            decode(class::PROTOCOL, &[0, 0, prot::STUFF]).fault,
            CanFault::Bus(CanErrorKind::Stuff)
        );
        assert_eq!(
            decode(class::PROTOCOL, &[0, 0, prot::FORM]).fault,
            CanFault::Bus(CanErrorKind::Form)
        );
        assert_eq!(
            decode(class::PROTOCOL, &[0, 0, prot::BIT1]).fault,
            CanFault::Bus(CanErrorKind::Bit)
        );
        assert_eq!(
            decode(class::NO_ACK, &[]).fault,
            CanFault::Bus(CanErrorKind::Acknowledge)
        );
        assert_eq!(
            decode(class::CONTROLLER, &[0, ctrl::RX_OVERFLOW]).fault,
            CanFault::Bus(CanErrorKind::Overrun)
        );
        assert_eq!(decode(class::TX_TIMEOUT, &[]).fault, CanFault::TxTimeout);
        assert_eq!(
            decode(class::TRANSCEIVER, &[0, 0, 0, 0, 0x04]).fault,
            CanFault::Transceiver
        );
        let r = decode(class::RESTARTED, &[]);
        assert_eq!(
            (r.fault, r.state),
            (CanFault::Restarted, Some(BusState::ErrorActive))
        );
        assert_eq!(
            decode(class::CONTROLLER, &[0, ctrl::TX_WARNING]).state,
            Some(BusState::ErrorWarning)
        );
    }

    #[test]
    fn any_bytes_never_panic() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for _ in 0..100_000 {
            let data = next().to_le_bytes();
            let len = (next() % 9) as usize;
            let r = decode(next() as u32, &data[..len]);
            // A reported bus-off is always the fault.
            assert!(r.state != Some(BusState::BusOff) || r.fault == CanFault::BusOff);
        }
    }
}
