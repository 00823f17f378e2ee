//! Heartbeat producer and consumer (CiA 301 §7.2.8.3.2.2): a node sends its NMT state every
//! producer time (object 0x1017); a consumer that misses it for its consumer time (0x1016) knows
//! the node is lost.

use hal::Nanos;
use hal::can::CanFrame;

use crate::cob::{self, NodeId};
use crate::nmt::NmtState;

/// The heartbeat (or boot-up, [`NmtState::BootUp`]) frame of `node`.
pub fn frame(node: NodeId, state: NmtState) -> CanFrame {
    CanFrame::standard(cob::of(cob::HEARTBEAT, node), &[state as u8]).unwrap_or_default()
}

/// Sends the node's heartbeat every producer time.
#[derive(Debug, Clone, Copy)]
pub struct HeartbeatProducer {
    period_ns: Nanos,
    next_ns: Nanos,
}

impl HeartbeatProducer {
    /// A producer with a period of `period_ms` (0: disabled, as 0x1017 = 0 means).
    pub const fn new(period_ms: u16) -> Self {
        Self {
            period_ns: period_ms as Nanos * 1_000_000,
            next_ns: 0,
        }
    }

    /// Changes the period (a write to 0x1017) from `now` on.
    pub fn set_period_ms(&mut self, period_ms: u16, now: Nanos) {
        self.period_ns = Nanos::from(period_ms) * 1_000_000;
        self.next_ns = now + self.period_ns;
    }

    /// True when a heartbeat is due at `now` (then the next one is scheduled).
    pub fn due(&mut self, now: Nanos) -> bool {
        if self.period_ns == 0 || now < self.next_ns {
            return false;
        }
        // Skip missed periods rather than bursting: the bus needs one frame, not a backlog.
        self.next_ns = now + self.period_ns - (now - self.next_ns) % self.period_ns;
        true
    }

    /// When the next heartbeat is due (`Nanos::MAX` when disabled).
    pub const fn next_due(&self) -> Nanos {
        if self.period_ns == 0 {
            Nanos::MAX
        } else {
            self.next_ns
        }
    }
}

/// What a consumer knows about one producer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Liveness {
    /// No heartbeat seen since the consumer started watching.
    NotSeen,
    /// The last heartbeat is within the consumer time; its state.
    Alive(NmtState),
    /// No heartbeat for longer than the consumer time.
    Lost,
}

/// Watches one node's heartbeat.
#[derive(Debug, Clone, Copy)]
pub struct HeartbeatConsumer {
    timeout_ns: Nanos,
    last_ns: Option<Nanos>,
    state: Option<NmtState>,
}

impl HeartbeatConsumer {
    /// A consumer that declares the node lost after `timeout_ns` without a heartbeat.
    pub const fn new(timeout_ns: Nanos) -> Self {
        Self {
            timeout_ns,
            last_ns: None,
            state: None,
        }
    }

    /// Forgets what was seen (a restart of the node's bring-up).
    pub fn reset(&mut self) {
        self.last_ns = None;
        self.state = None;
    }

    /// A heartbeat frame's data arrived at `now`; returns the state it reports.
    pub fn on_heartbeat(&mut self, now: Nanos, data: &[u8]) -> Option<NmtState> {
        let state = NmtState::from_u8(*data.first()?)?;
        self.last_ns = Some(now);
        self.state = Some(state);
        Some(state)
    }

    /// The producer's liveness at `now`.
    pub fn check(&self, now: Nanos) -> Liveness {
        match (self.last_ns, self.state) {
            (Some(t), Some(s)) if now.saturating_sub(t) <= self.timeout_ns => Liveness::Alive(s),
            (Some(_), Some(_)) => Liveness::Lost,
            _ => Liveness::NotSeen,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn producer_keeps_its_period_and_consumer_times_out() {
        let mut p = HeartbeatProducer::new(100);
        assert!(p.due(0));
        assert!(!p.due(99_000_000));
        assert!(p.due(100_000_000));
        // Late by 2.5 periods: one heartbeat, back on the grid.
        assert!(p.due(350_000_000));
        assert_eq!(p.next_due(), 400_000_000);
        assert!(!HeartbeatProducer::new(0).due(1 << 40));

        let n = NodeId::new(9).expect("valid");
        let f = frame(n, NmtState::Operational);
        assert_eq!((f.standard_id(), f.data8()[0]), (Some(0x709), 5));
        let mut c = HeartbeatConsumer::new(250_000_000);
        assert_eq!(c.check(0), Liveness::NotSeen);
        assert_eq!(c.on_heartbeat(10, f.data8()), Some(NmtState::Operational));
        assert_eq!(c.check(250_000_010), Liveness::Alive(NmtState::Operational));
        assert_eq!(c.check(250_000_011), Liveness::Lost);
        assert_eq!(c.on_heartbeat(11, &[0x42]), None);
        assert_eq!(c.on_heartbeat(11, &[]), None);
    }
}
