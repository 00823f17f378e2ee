//! SDO: the service data object protocol (CiA 301 §7.2.4), expedited and segmented transfer.
//! [`codec`] turns the eight data bytes into messages and back; [`server`] serves an object
//! dictionary; [`client`] runs one transfer at a time without blocking.

pub mod client;
pub mod codec;
pub mod server;

pub use client::{SdoClient, SdoError, SdoStep};
pub use codec::{ClientMsg, ServerMsg};
pub use server::SdoServer;

/// The longest value one transfer moves: the dictionary's ([`crate::od::MAX_VALUE`]).
pub const MAX_TRANSFER: usize = crate::od::MAX_VALUE;

/// SDO abort codes (CiA 301 §7.2.4.3.17, table 22).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AbortCode {
    /// 0x0503_0000 toggle bit not alternated.
    Toggle,
    /// 0x0504_0000 SDO protocol timed out.
    Timeout,
    /// 0x0504_0001 client/server command specifier not valid or unknown.
    Command,
    /// 0x0504_0005 out of memory.
    OutOfMemory,
    /// 0x0601_0000 unsupported access to an object.
    Unsupported,
    /// 0x0601_0001 attempt to read a write-only object.
    WriteOnly,
    /// 0x0601_0002 attempt to write a read-only object.
    ReadOnly,
    /// 0x0602_0000 object does not exist in the object dictionary.
    NoObject,
    /// 0x0604_0041 object cannot be mapped to the PDO.
    NotMappable,
    /// 0x0604_0042 the number and length of the objects to be mapped would exceed PDO length.
    PdoLength,
    /// 0x0607_0010 data type does not match, length of service parameter does not match.
    LengthMismatch,
    /// 0x0607_0012 data type does not match, length of service parameter too high.
    LengthTooHigh,
    /// 0x0607_0013 data type does not match, length of service parameter too low.
    LengthTooLow,
    /// 0x0609_0011 sub-index does not exist.
    NoSubIndex,
    /// 0x0609_0030 invalid value for parameter.
    ValueRange,
    /// 0x0800_0000 general error.
    General,
    /// 0x0800_0022 data cannot be transferred or stored because of the present device state.
    DeviceState,
    /// Any other code, as received.
    Other(u32),
}

impl AbortCode {
    /// The 32-bit code on the wire.
    pub const fn code(self) -> u32 {
        match self {
            Self::Toggle => 0x0503_0000,
            Self::Timeout => 0x0504_0000,
            Self::Command => 0x0504_0001,
            Self::OutOfMemory => 0x0504_0005,
            Self::Unsupported => 0x0601_0000,
            Self::WriteOnly => 0x0601_0001,
            Self::ReadOnly => 0x0601_0002,
            Self::NoObject => 0x0602_0000,
            Self::NotMappable => 0x0604_0041,
            Self::PdoLength => 0x0604_0042,
            Self::LengthMismatch => 0x0607_0010,
            Self::LengthTooHigh => 0x0607_0012,
            Self::LengthTooLow => 0x0607_0013,
            Self::NoSubIndex => 0x0609_0011,
            Self::ValueRange => 0x0609_0030,
            Self::General => 0x0800_0000,
            Self::DeviceState => 0x0800_0022,
            Self::Other(c) => c,
        }
    }

    /// The abort of a wire code (unknown codes are kept as [`AbortCode::Other`]).
    pub const fn from_code(c: u32) -> Self {
        match c {
            0x0503_0000 => Self::Toggle,
            0x0504_0000 => Self::Timeout,
            0x0504_0001 => Self::Command,
            0x0504_0005 => Self::OutOfMemory,
            0x0601_0000 => Self::Unsupported,
            0x0601_0001 => Self::WriteOnly,
            0x0601_0002 => Self::ReadOnly,
            0x0602_0000 => Self::NoObject,
            0x0604_0041 => Self::NotMappable,
            0x0604_0042 => Self::PdoLength,
            0x0607_0010 => Self::LengthMismatch,
            0x0607_0012 => Self::LengthTooHigh,
            0x0607_0013 => Self::LengthTooLow,
            0x0609_0011 => Self::NoSubIndex,
            0x0609_0030 => Self::ValueRange,
            0x0800_0000 => Self::General,
            0x0800_0022 => Self::DeviceState,
            c => Self::Other(c),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn abort_codes_round_trip() {
        for c in [
            0x0503_0000,
            0x0504_0000,
            0x0601_0002,
            0x0602_0000,
            0x0609_0011,
            0x1234_5678,
        ] {
            assert_eq!(AbortCode::from_code(c).code(), c);
        }
        assert_eq!(AbortCode::from_code(0x0602_0000), AbortCode::NoObject);
    }
}
