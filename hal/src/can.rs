//! CAN bus access through the `embedded-can` traits, shared by the real SocketCAN driver, the
//! simulated bus and its bridge to another process, so one protocol implementation (CANopen, the
//! force sensor) serves all of them.
//!
//! A [`CanBus`] is `embedded_can::nb::Can` whose errors say which [`CanFault`] they are: generic
//! code sees a corrupted frame, a full queue or a bus-off the same way on every backend. Backends
//! that know their controller's state and can restart it after a bus-off also implement
//! [`CanController`]. [`CanFrame`] is the one fixed-size frame type of the project (classic CAN,
//! up to 8 data bytes), `Copy` and serialisable for records and wire messages.

use serde::{Deserialize, Serialize};

pub use embedded_can::{
    Error as CanError, ErrorKind as CanErrorKind, ExtendedId, Frame, Id, StandardId,
};

/// A non-blocking CAN bus: `transmit` and `receive` return `WouldBlock` instead of waiting, and
/// every error names its [`CanFault`].
pub trait CanBus: embedded_can::nb::Can<Frame: Frame + Copy, Error: AsCanFault> {}

impl<T: embedded_can::nb::Can<Frame: Frame + Copy, Error: AsCanFault>> CanBus for T {}

/// The state of a CAN controller after ISO 11898-1's fault confinement (error counters TEC/REC).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum BusState {
    /// Both error counters below 96: normal operation.
    #[default]
    ErrorActive,
    /// An error counter at 96 or more (the warning limit of most controllers).
    ErrorWarning,
    /// An error counter at 128 or more: the node sends passive error flags only.
    ErrorPassive,
    /// The transmit error counter passed 255: the node is off the bus until restarted.
    BusOff,
}

/// A controller whose state can be read and that can be restarted after a bus-off.
pub trait CanController {
    /// The controller's fault-confinement state as last seen.
    fn bus_state(&self) -> BusState;

    /// Asks the controller to leave bus-off (it rejoins after 128 × 11 recessive bits on a real
    /// bus). Backends that need privileges for it say so in their error.
    fn restart(&mut self) -> Result<(), CanFault>;
}

/// What went wrong on a CAN bus, in terms a protocol can act on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum CanFault {
    /// A frame was destroyed on the bus (bit, stuff, CRC, form or acknowledge error) or a queue
    /// overran; the `embedded-can` kind says which.
    Bus(CanErrorKind),
    /// The controller became error passive (an error counter reached 128).
    ErrorPassive,
    /// The controller went bus-off: it neither sends nor receives until restarted.
    BusOff,
    /// The controller was restarted after a bus-off.
    Restarted,
    /// A frame waited too long to be sent.
    TxTimeout,
    /// A problem of the transceiver or wiring (CAN_H/CAN_L short or open).
    Transceiver,
    /// The interface or the bus's other end is gone.
    Disconnected,
}

impl CanFault {
    /// True for a bus-off: the node is off the bus until restarted.
    pub const fn is_bus_off(self) -> bool {
        matches!(self, Self::BusOff)
    }

    /// One byte for wire messages and records ([`CanFault::from_code`] inverts it).
    pub const fn code(self) -> u8 {
        match self {
            Self::Bus(k) => match k {
                CanErrorKind::Overrun => 1,
                CanErrorKind::Bit => 2,
                CanErrorKind::Stuff => 3,
                CanErrorKind::Crc => 4,
                CanErrorKind::Form => 5,
                CanErrorKind::Acknowledge => 6,
                _ => 7,
            },
            Self::ErrorPassive => 16,
            Self::BusOff => 17,
            Self::Restarted => 18,
            Self::TxTimeout => 19,
            Self::Transceiver => 20,
            Self::Disconnected => 21,
        }
    }

    /// The fault of a [`CanFault::code`] byte; `None` for a byte no fault encodes to.
    pub const fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            1 => Self::Bus(CanErrorKind::Overrun),
            2 => Self::Bus(CanErrorKind::Bit),
            3 => Self::Bus(CanErrorKind::Stuff),
            4 => Self::Bus(CanErrorKind::Crc),
            5 => Self::Bus(CanErrorKind::Form),
            6 => Self::Bus(CanErrorKind::Acknowledge),
            7 => Self::Bus(CanErrorKind::Other),
            16 => Self::ErrorPassive,
            17 => Self::BusOff,
            18 => Self::Restarted,
            19 => Self::TxTimeout,
            20 => Self::Transceiver,
            21 => Self::Disconnected,
            _ => return None,
        })
    }
}

impl embedded_can::Error for CanFault {
    fn kind(&self) -> CanErrorKind {
        match self {
            Self::Bus(k) => *k,
            _ => CanErrorKind::Other,
        }
    }
}

impl crate::Error for CanFault {
    fn kind(&self) -> crate::ErrorKind {
        match self {
            Self::Bus(k) => error_kind(*k),
            Self::BusOff | Self::Disconnected => crate::ErrorKind::Disconnected,
            Self::TxTimeout => crate::ErrorKind::Timeout,
            Self::ErrorPassive | Self::Transceiver => crate::ErrorKind::DeviceFault,
            Self::Restarted => crate::ErrorKind::Other,
        }
    }
}

/// An error type that can say which [`CanFault`] it is (required of every [`CanBus`]).
pub trait AsCanFault: embedded_can::Error {
    /// The fault this error is.
    fn fault(&self) -> CanFault;
}

impl AsCanFault for CanFault {
    fn fault(&self) -> CanFault {
        *self
    }
}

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

/// A classic CAN frame (data or remote, standard or extended identifier, 0-8 data bytes) of fixed
/// size: copied, queued and recorded without allocation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct CanFrame {
    raw_id: u32,
    extended: bool,
    remote: bool,
    dlc: u8,
    data: [u8; 8],
}

impl CanFrame {
    /// A data frame with the 11-bit identifier `id` (a CANopen COB-ID); `None` when `id` is above
    /// 0x7FF or `data` is longer than 8 bytes.
    pub fn standard(id: u16, data: &[u8]) -> Option<Self> {
        Self::new(StandardId::new(id)?, data)
    }

    /// The same frame in this type, from any `embedded-can` frame.
    pub fn from_frame<F: Frame>(f: &F) -> Self {
        let (raw_id, extended) = match f.id() {
            Id::Standard(s) => (u32::from(s.as_raw()), false),
            Id::Extended(e) => (e.as_raw(), true),
        };
        let mut data = [0u8; 8];
        let d = f.data();
        let n = d.len().min(8);
        data[..n].copy_from_slice(&d[..n]);
        Self {
            raw_id,
            extended,
            remote: f.is_remote_frame(),
            dlc: f.dlc().min(8) as u8,
            data,
        }
    }

    /// This frame as another `embedded-can` frame type (a backend's own).
    pub fn to_frame<F: Frame>(&self) -> Option<F> {
        if self.remote {
            F::new_remote(self.id(), usize::from(self.dlc))
        } else {
            F::new(self.id(), self.data())
        }
    }

    /// A frame from its parts as they travel in wire messages; `None` when they are not a frame
    /// (an identifier out of range, a DLC above 8).
    pub fn from_parts(
        raw_id: u32,
        extended: bool,
        remote: bool,
        dlc: u8,
        data: [u8; 8],
    ) -> Option<Self> {
        let id_ok = if extended {
            raw_id <= 0x1FFF_FFFF
        } else {
            raw_id <= 0x7FF
        };
        (id_ok && dlc <= 8).then(|| {
            let mut data = data;
            if remote {
                data = [0; 8];
            } else {
                data[usize::from(dlc)..].fill(0);
            }
            Self {
                raw_id,
                extended,
                remote,
                dlc,
                data,
            }
        })
    }

    /// The identifier as a number (11 or 29 bits).
    pub const fn raw_id(&self) -> u32 {
        self.raw_id
    }

    /// The 11-bit identifier of a standard frame (a CANopen COB-ID); `None` for an extended one.
    pub fn standard_id(&self) -> Option<u16> {
        (!self.extended).then_some(self.raw_id as u16)
    }

    /// The data bytes (empty for a remote frame); also `Frame::data`, here without the import.
    pub fn data(&self) -> &[u8] {
        if self.remote {
            &[]
        } else {
            &self.data[..usize::from(self.dlc).min(8)]
        }
    }

    /// All eight data bytes, zero past the DLC (handy for fixed-offset decoding).
    pub const fn data8(&self) -> &[u8; 8] {
        &self.data
    }
}

impl Frame for CanFrame {
    fn new(id: impl Into<Id>, data: &[u8]) -> Option<Self> {
        if data.len() > 8 {
            return None;
        }
        let mut bytes = [0u8; 8];
        bytes[..data.len()].copy_from_slice(data);
        let (raw_id, extended) = match id.into() {
            Id::Standard(s) => (u32::from(s.as_raw()), false),
            Id::Extended(e) => (e.as_raw(), true),
        };
        Some(Self {
            raw_id,
            extended,
            remote: false,
            dlc: data.len() as u8,
            data: bytes,
        })
    }

    fn new_remote(id: impl Into<Id>, dlc: usize) -> Option<Self> {
        let mut f = Self::new(id, &[])?;
        if dlc > 8 {
            return None;
        }
        f.remote = true;
        f.dlc = dlc as u8;
        Some(f)
    }

    fn is_extended(&self) -> bool {
        self.extended
    }

    fn is_remote_frame(&self) -> bool {
        self.remote
    }

    fn id(&self) -> Id {
        if self.extended {
            // Built only from valid identifiers, so the fallback is never taken.
            ExtendedId::new(self.raw_id).map_or(Id::Standard(StandardId::ZERO), Id::Extended)
        } else {
            StandardId::new(self.raw_id as u16).map_or(Id::Standard(StandardId::ZERO), Id::Standard)
        }
    }

    fn dlc(&self) -> usize {
        usize::from(self.dlc)
    }

    fn data(&self) -> &[u8] {
        CanFrame::data(self)
    }
}

/// Frames a [`CanRxLog`] holds (our choice: two drives answer a SYNC with four TPDOs, plus
/// heartbeats and an EMCY now and then; 16 leaves room, and a fixed array keeps a record's cycle
/// small).
pub const RX_LOG_FRAMES: usize = 16;

/// What a driver received from its bus in one cycle, as a record keeps it: the frames in order
/// (the first [`RX_LOG_FRAMES`]; `overflow` counts the rest) and the faults the bus reported.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CanRxLog {
    /// The frames; the first `count` are valid.
    pub frames: [CanFrame; RX_LOG_FRAMES],
    /// Frames held.
    pub count: u8,
    /// Frames received that did not fit.
    pub overflow: u8,
    /// Faults reported ([`CanFault::code`]), the first four.
    pub faults: [u8; 4],
    /// Faults reported, all.
    pub fault_count: u8,
}

impl CanRxLog {
    /// Empties the log for a new cycle.
    pub fn clear(&mut self) {
        self.count = 0;
        self.overflow = 0;
        self.fault_count = 0;
    }

    /// Adds a received frame or fault.
    pub fn push(&mut self, r: Result<&CanFrame, CanFault>) {
        match r {
            Ok(f) => match self.frames.get_mut(usize::from(self.count)) {
                Some(slot) => {
                    *slot = *f;
                    self.count += 1;
                }
                None => self.overflow = self.overflow.saturating_add(1),
            },
            Err(e) => {
                if let Some(slot) = self.faults.get_mut(usize::from(self.fault_count)) {
                    *slot = e.code();
                }
                self.fault_count = self.fault_count.saturating_add(1);
            }
        }
    }

    /// The frames held.
    pub fn frames(&self) -> &[CanFrame] {
        &self.frames[..usize::from(self.count).min(RX_LOG_FRAMES)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip_through_parts_and_embedded_can() {
        let f = CanFrame::standard(0x181, &[1, 2, 3]).expect("valid");
        assert_eq!(
            (f.standard_id(), f.dlc(), f.data()),
            (Some(0x181), 3, &[1u8, 2, 3][..])
        );
        let g = CanFrame::from_parts(f.raw_id(), false, false, 3, *f.data8()).expect("valid");
        assert_eq!(f, g);
        assert_eq!(CanFrame::from_frame(&f), f);
        assert!(CanFrame::standard(0x800, &[]).is_none());
        assert!(CanFrame::standard(1, &[0; 9]).is_none());
        assert!(CanFrame::from_parts(0x800, false, false, 0, [0; 8]).is_none());
        assert!(CanFrame::from_parts(1, false, false, 9, [0; 8]).is_none());
        let r = CanFrame::new_remote(ExtendedId::MAX, 4).expect("valid");
        assert!(r.is_remote_frame() && r.is_extended() && r.data().is_empty());
    }

    #[test]
    fn fault_codes_round_trip() {
        for code in 0..=255u8 {
            if let Some(f) = CanFault::from_code(code) {
                assert_eq!(f.code(), code);
            }
        }
        assert!(CanFault::BusOff.is_bus_off());
        assert_eq!(
            crate::Error::kind(&CanFault::BusOff),
            crate::ErrorKind::Disconnected
        );
    }

    #[test]
    fn a_rx_log_keeps_frames_and_faults_and_counts_the_overflow() {
        let mut log = CanRxLog::default();
        let f = CanFrame::standard(0x181, &[1, 2]).expect("valid");
        for _ in 0..RX_LOG_FRAMES + 3 {
            log.push(Ok(&f));
        }
        log.push(Err(CanFault::BusOff));
        assert_eq!((log.frames().len(), log.overflow), (RX_LOG_FRAMES, 3));
        assert_eq!(
            (log.fault_count, log.faults[0]),
            (1, CanFault::BusOff.code())
        );
        log.clear();
        assert!(log.frames().is_empty() && log.fault_count == 0);
    }
}
