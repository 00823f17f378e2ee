//! SYNC producer and consumer (CiA 301 §7.2.5): one frame that every synchronous PDO keys on.

use hal::Nanos;
use hal::can::CanFrame;

use crate::cob;

/// Sends SYNC every communication cycle period (object 0x1006), with the optional counter of
/// 0x1019 (1..=max, then 1 again).
#[derive(Debug, Clone, Copy)]
pub struct SyncProducer {
    period_ns: Nanos,
    next_ns: Nanos,
    counter_max: u8,
    counter: u8,
}

impl SyncProducer {
    /// A producer with period `period_ns` starting at `start_ns`; `counter_max` 0 sends SYNC
    /// without the counter byte, 2..=240 with it (CiA 301 §7.5.2.22).
    pub const fn new(period_ns: Nanos, start_ns: Nanos, counter_max: u8) -> Self {
        Self {
            period_ns,
            next_ns: start_ns,
            counter_max,
            counter: 0,
        }
    }

    /// The SYNC frame due at `now`, if one is (the grid is kept; missed periods are skipped).
    pub fn poll(&mut self, now: Nanos) -> Option<CanFrame> {
        if self.period_ns == 0 || now < self.next_ns {
            return None;
        }
        self.next_ns = now + self.period_ns - (now - self.next_ns) % self.period_ns;
        Some(self.frame())
    }

    /// The next SYNC frame regardless of time (a control loop that sends one every cycle).
    pub fn frame(&mut self) -> CanFrame {
        if self.counter_max < 2 {
            return CanFrame::standard(cob::SYNC, &[]).unwrap_or_default();
        }
        self.counter = if self.counter >= self.counter_max {
            1
        } else {
            self.counter + 1
        };
        CanFrame::standard(cob::SYNC, &[self.counter]).unwrap_or_default()
    }
}

/// Decodes a SYNC frame's data: its counter, if it has one.
pub fn decode(data: &[u8]) -> Option<u8> {
    data.first().copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counter_wraps_and_period_keeps_its_grid() {
        let mut s = SyncProducer::new(1_000_000, 0, 3);
        let counters: [Option<u8>; 4] = core::array::from_fn(|_| decode(s.frame().data()));
        assert_eq!(counters, [Some(1), Some(2), Some(3), Some(1)]);
        let mut p = SyncProducer::new(1_000_000, 0, 0);
        assert!(
            p.poll(0)
                .is_some_and(|f| f.data().is_empty() && f.standard_id() == Some(0x80))
        );
        assert!(p.poll(999_999).is_none());
        assert!(p.poll(2_500_000).is_some());
        assert!(p.poll(2_999_999).is_none());
        assert!(p.poll(3_000_000).is_some());
    }
}
