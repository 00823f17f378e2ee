//! The bus side of a CANopen cycle: a bounded transmit queue and the receive pump, over any
//! `hal::can::CanBus`, so the protocol state machines never touch a bus themselves.

use hal::can::{AsCanFault, CanBus, CanFault, CanFrame};

/// Frames one cycle may queue before they are sent. Our choice: two drives and six joints
/// send one RPDO each plus SYNC and NMT/SDO traffic during bring-up; 32 leaves room for all.
pub const TX_CAPACITY: usize = 32;

/// Frames queued by the protocol code of one cycle, sent in order by [`TxQueue::flush`].
#[derive(Debug, Clone, Default)]
pub struct TxQueue {
    frames: heapless::Deque<CanFrame, TX_CAPACITY>,
    dropped: u64,
}

impl TxQueue {
    /// An empty queue.
    pub const fn new() -> Self {
        Self {
            frames: heapless::Deque::new(),
            dropped: 0,
        }
    }

    /// Queues a frame; a full queue drops it (counted) and returns false.
    pub fn push(&mut self, f: CanFrame) -> bool {
        let ok = self.frames.push_back(f).is_ok();
        if !ok {
            self.dropped += 1;
        }
        ok
    }

    /// Queues a standard-id data frame.
    pub fn send(&mut self, cob: u16, data: &[u8]) -> bool {
        match CanFrame::standard(cob, data) {
            Some(f) => self.push(f),
            None => false,
        }
    }

    /// Frames waiting.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when nothing waits.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// Frames dropped because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Forgets every queued frame (a node that went silent).
    pub fn clear(&mut self) {
        self.frames.clear();
    }

    /// Takes the oldest frame (a test or a bridge that moves frames itself).
    pub fn pop(&mut self) -> Option<CanFrame> {
        self.frames.pop_front()
    }

    /// Hands queued frames to `bus` until it would block; the rest wait for the next cycle.
    /// The frames sent, or the bus's fault (the frame that met it stays queued).
    pub fn flush<B: CanBus>(&mut self, bus: &mut B) -> Result<usize, CanFault> {
        let mut sent = 0;
        while let Some(f) = self.frames.front() {
            let Some(frame) = f.to_frame::<B::Frame>() else {
                // Cannot happen for frames built here; drop it rather than stall the queue.
                self.frames.pop_front();
                self.dropped += 1;
                continue;
            };
            match bus.transmit(&frame) {
                Ok(_) => {
                    self.frames.pop_front();
                    sent += 1;
                }
                Err(nb::Error::WouldBlock) => break,
                Err(nb::Error::Other(e)) => return Err(e.fault()),
            }
        }
        Ok(sent)
    }
}

/// Receives at most `max` frames or faults from `bus` and hands each to `sink`; stops early when
/// nothing more is waiting. The number handled. The bound keeps a babbling node from stretching
/// a cycle.
pub fn receive<B: CanBus>(
    bus: &mut B,
    max: usize,
    mut sink: impl FnMut(Result<CanFrame, CanFault>),
) -> usize {
    for n in 0..max {
        match bus.receive() {
            Ok(f) => sink(Ok(CanFrame::from_frame(&f))),
            Err(nb::Error::WouldBlock) => return n,
            Err(nb::Error::Other(e)) => sink(Err(e.fault())),
        }
    }
    max
}
