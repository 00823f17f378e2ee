//! Emergency messages (CiA 301 §7.2.7): an error code (CiA 301 table 21, device profiles add
//! their own), the error register (0x1001) and five manufacturer bytes.

use hal::can::CanFrame;

use crate::cob::{self, NodeId};

/// Error codes used here (CiA 301 table 21; CiA 402 refines the 0x2xxx-0x8xxx ranges).
pub mod code {
    /// Error reset or no error: the node's earlier errors are gone.
    pub const NO_ERROR: u16 = 0x0000;
    /// Generic error.
    pub const GENERIC: u16 = 0x1000;
    /// Current, device output side: over-current (CiA 402: motor over-current).
    pub const OVER_CURRENT: u16 = 0x2310;
    /// Mains over-voltage.
    pub const OVER_VOLTAGE: u16 = 0x3210;
    /// Excess ambient or device temperature.
    pub const OVER_TEMPERATURE: u16 = 0x4310;
    /// CAN overrun (objects lost).
    pub const CAN_OVERRUN: u16 = 0x8110;
    /// CAN in error passive mode.
    pub const CAN_PASSIVE: u16 = 0x8120;
    /// Life guard or heartbeat error.
    pub const HEARTBEAT: u16 = 0x8130;
    /// Recovered from bus off.
    pub const BUS_OFF_RECOVERED: u16 = 0x8140;
    /// PDO not processed due to length error.
    pub const PDO_LENGTH: u16 = 0x8210;
    /// Following error (CiA 402: position control deviation too large).
    pub const FOLLOWING_ERROR: u16 = 0x8611;
}

/// Bits of the error register (0x1001, CiA 301 table 48).
pub mod register {
    /// Generic error (set with any other bit).
    pub const GENERIC: u8 = 0x01;
    /// Current.
    pub const CURRENT: u8 = 0x02;
    /// Voltage.
    pub const VOLTAGE: u8 = 0x04;
    /// Temperature.
    pub const TEMPERATURE: u8 = 0x08;
    /// Communication error (overrun, error state).
    pub const COMMUNICATION: u8 = 0x10;
}

/// One emergency message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Emcy {
    /// The error code ([`code`]).
    pub code: u16,
    /// The error register ([`register`] bits).
    pub register: u8,
    /// Manufacturer-specific bytes.
    pub vendor: [u8; 5],
}

impl Emcy {
    /// An emergency with no manufacturer bytes.
    pub const fn new(code: u16, register: u8) -> Self {
        Self {
            code,
            register,
            vendor: [0; 5],
        }
    }

    /// True for the "error reset / no error" message.
    pub const fn is_reset(&self) -> bool {
        self.code == code::NO_ERROR
    }

    /// The eight data bytes.
    pub fn encode(&self) -> [u8; 8] {
        let c = self.code.to_le_bytes();
        let v = self.vendor;
        [c[0], c[1], self.register, v[0], v[1], v[2], v[3], v[4]]
    }

    /// The frame `node` sends.
    pub fn frame(&self, node: NodeId) -> CanFrame {
        CanFrame::standard(cob::of(cob::EMCY, node), &self.encode()).unwrap_or_default()
    }

    /// Decodes an EMCY frame's data; `None` when it is shorter than the code and register (a
    /// zero-length frame on an EMCY COB-ID is not an emergency).
    pub fn decode(data: &[u8]) -> Option<Self> {
        if data.len() < 3 {
            return None;
        }
        let mut vendor = [0u8; 5];
        let rest = &data[3..data.len().min(8)];
        vendor[..rest.len()].copy_from_slice(rest);
        Some(Self {
            code: u16::from_le_bytes([data[0], data[1]]),
            register: data[2],
            vendor,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn over_current_round_trips() {
        let e = Emcy {
            code: code::OVER_CURRENT,
            register: register::GENERIC | register::CURRENT,
            vendor: [1, 2, 3, 4, 5],
        };
        let f = e.frame(NodeId::new(0x21).expect("valid"));
        assert_eq!(f.standard_id(), Some(0xA1));
        assert_eq!(&f.data()[..3], &[0x10, 0x23, 0x03]);
        assert_eq!(Emcy::decode(f.data()), Some(e));
        assert_eq!(Emcy::decode(&[0, 0, 0]), Some(Emcy::new(0, 0)));
        assert!(Emcy::decode(&[0x10, 0x23]).is_none());
        assert!(Emcy::new(0, 0).is_reset());
    }
}
