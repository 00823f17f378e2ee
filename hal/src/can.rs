//! CAN bus access through the `embedded-can` traits, shared by the real SocketCAN driver and the
//! simulated bus, so one protocol implementation serves both.

pub use embedded_can::{
    Error as CanError, ErrorKind as CanErrorKind, ExtendedId, Frame, Id, StandardId,
};

/// A non-blocking CAN bus: `transmit` and `receive` return `WouldBlock` instead of waiting.
pub trait CanBus: embedded_can::nb::Can {}

impl<T: embedded_can::nb::Can> CanBus for T {}

/// Maps a CAN bus error to the generic hal error kind.
pub fn error_kind(kind: CanErrorKind) -> crate::ErrorKind {
    match kind {
        CanErrorKind::Overrun => crate::ErrorKind::Busy,
        CanErrorKind::Bit
        | CanErrorKind::Stuff
        | CanErrorKind::Crc
        | CanErrorKind::Form
        | CanErrorKind::Acknowledge => crate::ErrorKind::InvalidData,
        _ => crate::ErrorKind::Other,
    }
}
