//! A device reading with its freshness status and timestamp.

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::error::ErrorKind;

/// How much a reading can be trusted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Status {
    /// Measured in this cycle's read window.
    Fresh,
    /// The last good value, older than the device's freshness limit.
    Stale,
    /// No usable value; the value field holds the last good one (or the default).
    Failed(ErrorKind),
}

impl Status {
    /// Encodes the status as one byte (0 fresh, 1 stale, 0x80 | kind failed) for records and wire messages.
    pub const fn to_u8(self) -> u8 {
        match self {
            Self::Fresh => 0,
            Self::Stale => 1,
            Self::Failed(kind) => 0x80 | kind as u8,
        }
    }

    /// Decodes [`Status::to_u8`]; `None` for a byte no status encodes to.
    pub const fn from_u8(v: u8) -> Option<Self> {
        match v {
            0 => Some(Self::Fresh),
            1 => Some(Self::Stale),
            v if v & 0x80 != 0 => match ErrorKind::from_u8(v & 0x7f) {
                Some(kind) => Some(Self::Failed(kind)),
                None => None,
            },
            _ => None,
        }
    }
}

/// A value read from a device, when it was taken, and whether it can be trusted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Reading<T> {
    /// The value (the last good one when the status is not fresh).
    pub value: T,
    /// Freshness of the value.
    pub status: Status,
    /// When the value was measured, in the hal clock's nanoseconds.
    pub stamp_ns: Nanos,
}

/// No reading yet: the default value, failed as disconnected, at time 0.
impl<T: Default> Default for Reading<T> {
    fn default() -> Self {
        Self::failed(T::default(), ErrorKind::Disconnected, 0)
    }
}

impl<T> Reading<T> {
    /// A fresh reading taken at `stamp_ns`.
    pub const fn fresh(value: T, stamp_ns: Nanos) -> Self {
        Self {
            value,
            status: Status::Fresh,
            stamp_ns,
        }
    }

    /// A failed reading that keeps `last` as its value.
    pub const fn failed(last: T, kind: ErrorKind, stamp_ns: Nanos) -> Self {
        Self {
            value: last,
            status: Status::Failed(kind),
            stamp_ns,
        }
    }

    /// True when the value was measured in this read window.
    pub const fn is_fresh(&self) -> bool {
        matches!(self.status, Status::Fresh)
    }

    /// Marks a reading stale when it is older than `max_age_ns` at `now`.
    pub fn aged(mut self, now: Nanos, max_age_ns: Nanos) -> Self {
        if self.status == Status::Fresh && now.saturating_sub(self.stamp_ns) > max_age_ns {
            self.status = Status::Stale;
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_byte_round_trips() {
        let all = [
            Status::Fresh,
            Status::Stale,
            Status::Failed(ErrorKind::Disconnected),
            Status::Failed(ErrorKind::Timeout),
            Status::Failed(ErrorKind::Other),
        ];
        for s in all {
            assert_eq!(Status::from_u8(s.to_u8()), Some(s));
        }
        assert_eq!(Status::from_u8(2), None);
        assert_eq!(Status::from_u8(0x80), None);
    }

    #[test]
    fn old_fresh_reading_becomes_stale() {
        let r = Reading::fresh(1.0_f64, 1_000);
        assert_eq!(r.aged(1_500, 1_000).status, Status::Fresh);
        assert_eq!(r.aged(2_001, 1_000).status, Status::Stale);
        let f = Reading::failed(1.0_f64, ErrorKind::Timeout, 0);
        assert_eq!(f.aged(10_000, 1).status, Status::Failed(ErrorKind::Timeout));
    }
}
