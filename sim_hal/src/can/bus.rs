//! The simulated CAN bus: nodes attach, queue frames, and receive every frame another node
//! sent; frames take the time their bits take at the configured bit rate
//! ([`super::timing`]); when the bus falls idle the lowest identifier among the frames waiting
//! wins arbitration; faults (lost, corrupted and error frames, bus-off) are injected by seed or
//! by script. Time advances only through [`SimCanBus::step_to`], so runs are deterministic.
//!
//! Fault confinement follows ISO 11898-1 §12.1.4 in a reduced form: a transmitter whose frame
//! is destroyed adds 8 to its transmit error counter (TEC) and sends the frame again; a
//! receiver that sees an error adds 1 to its REC; a success subtracts 1. At 128 a node is error
//! passive, above 255 (TEC) bus-off; a bus-off node rejoins 128 × 11 bit times after a restart.

use std::collections::VecDeque;

use hal::Nanos;
use hal::can::{BusState, CanErrorKind, CanFault, CanFrame, Frame, Id};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::stats::BusStats;
use super::timing::{self, BUS_OFF_RECOVERY_BITS, ERROR_FRAME_BITS};

/// Set-up of a simulated bus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BusConfig {
    /// Bit rate, bit/s.
    pub bit_rate: u32,
    /// Seed of the random faults.
    pub seed: u64,
    /// Frames a node's receive queue holds (SocketCAN's default socket buffer holds a few
    /// hundred classic frames; our choice: 256).
    pub rx_capacity: usize,
    /// Frames a node's transmit queue holds (a controller's mailboxes plus the driver's queue;
    /// our choice: 64).
    pub tx_capacity: usize,
    /// The window over which the load is measured (our choice: 100 ms, ten 100 Hz cycles).
    pub load_window_ns: Nanos,
}

impl Default for BusConfig {
    fn default() -> Self {
        Self {
            bit_rate: 1_000_000,
            seed: 1,
            rx_capacity: 256,
            tx_capacity: 64,
            load_window_ns: 100_000_000,
        }
    }
}

/// A node attached to the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeHandle(pub(crate) usize);

/// What a node receives: a frame and when its last bit passed, or a fault.
pub type Received = Result<(CanFrame, Nanos), CanFault>;

#[derive(Debug)]
struct Node {
    tx: VecDeque<(CanFrame, Nanos)>,
    rx: VecDeque<Received>,
    rx_capacity: usize,
    overrun: bool,
    tec: u32,
    rec: u32,
    state: BusState,
    rejoin_at: Option<Nanos>,
    disconnected: bool,
}

impl Node {
    fn push_rx(&mut self, r: Received) -> bool {
        if self.rx.len() >= self.rx_capacity {
            self.overrun = true;
            return false;
        }
        self.rx.push_back(r);
        true
    }

    fn update_state(&mut self) {
        let before = self.state;
        self.state = if self.tec > 255 {
            BusState::BusOff
        } else if self.tec >= 128 || self.rec >= 128 {
            BusState::ErrorPassive
        } else if self.tec >= 96 || self.rec >= 96 {
            BusState::ErrorWarning
        } else {
            BusState::ErrorActive
        };
        match (before, self.state) {
            (BusState::BusOff, _) => self.state = BusState::BusOff,
            (_, BusState::BusOff) => {
                let _ = self.push_rx(Err(CanFault::BusOff));
            }
            (BusState::ErrorActive | BusState::ErrorWarning, BusState::ErrorPassive) => {
                let _ = self.push_rx(Err(CanFault::ErrorPassive));
            }
            _ => {}
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Fate {
    Delivered,
    Dropped,
    Corrupted,
}

#[derive(Debug, Clone, Copy)]
struct InFlight {
    node: usize,
    frame: CanFrame,
    queued: Nanos,
    start: Nanos,
    end: Nanos,
    bits: u32,
    fate: Fate,
}

/// Random and scripted faults.
#[derive(Debug, Clone, Default)]
pub struct Faults {
    /// Probability that a frame is lost (received by nobody; the sender thinks it was sent).
    pub drop_probability: f64,
    /// Probability that a frame is destroyed by a bit error (error frame, retransmission).
    pub corrupt_probability: f64,
    error_frames: VecDeque<Nanos>,
}

/// The bus.
#[derive(Debug)]
pub struct SimCanBus {
    cfg: BusConfig,
    nodes: Vec<Node>,
    now: Nanos,
    free_at: Nanos,
    in_flight: Option<InFlight>,
    rng: ChaCha8Rng,
    /// Faults to inject.
    pub faults: Faults,
    stats: BusStats,
}

/// The arbitration priority of an identifier: lower wins. The 11 base bits come first; a
/// standard frame beats an extended one of the same base (its IDE bit is dominant), and a data
/// frame a remote one.
fn priority(f: &CanFrame) -> u64 {
    let rtr = u64::from(f.is_remote_frame());
    match f.id() {
        Id::Standard(s) => (u64::from(s.as_raw()) << 20) | rtr,
        Id::Extended(e) => {
            let raw = u64::from(e.as_raw());
            ((raw >> 18) << 20) | (1 << 19) | ((raw & 0x3_FFFF) << 1) | rtr
        }
    }
}

impl SimCanBus {
    /// An idle bus with no nodes at time 0.
    pub fn new(cfg: BusConfig) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            stats: BusStats::new(cfg.load_window_ns),
            cfg,
            nodes: Vec::new(),
            now: 0,
            free_at: 0,
            in_flight: None,
            faults: Faults::default(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &BusConfig {
        &self.cfg
    }

    /// Attaches a node (set-up: allocates its queues).
    pub fn attach(&mut self) -> NodeHandle {
        self.nodes.push(Node {
            tx: VecDeque::with_capacity(self.cfg.tx_capacity),
            rx: VecDeque::with_capacity(self.cfg.rx_capacity),
            rx_capacity: self.cfg.rx_capacity,
            overrun: false,
            tec: 0,
            rec: 0,
            state: BusState::ErrorActive,
            rejoin_at: None,
            disconnected: false,
        });
        NodeHandle(self.nodes.len() - 1)
    }

    /// The bus's time: where the last [`SimCanBus::step_to`] left it.
    pub fn now(&self) -> Nanos {
        self.now
    }

    /// Measurements.
    pub fn stats(&self) -> &BusStats {
        &self.stats
    }

    /// The bus load over the window ending now.
    pub fn load(&self) -> f64 {
        self.stats.load(self.now)
    }

    /// Queues `f` from `node` at the bus's time; `WouldBlock` when its queue is full.
    pub fn transmit(&mut self, node: NodeHandle, f: CanFrame) -> nb::Result<(), CanFault> {
        let now = self.now;
        let n = &mut self.nodes[node.0];
        if n.state == BusState::BusOff {
            return Err(nb::Error::Other(CanFault::BusOff));
        }
        if n.disconnected {
            // A cut transmit line: the frame goes nowhere.
            return Ok(());
        }
        if n.tx.len() >= self.cfg.tx_capacity {
            return Err(nb::Error::WouldBlock);
        }
        n.tx.push_back((f, now));
        Ok(())
    }

    /// The next frame or fault `node` received.
    pub fn receive(&mut self, node: NodeHandle) -> Option<Received> {
        let n = &mut self.nodes[node.0];
        if std::mem::take(&mut n.overrun) {
            return Some(Err(CanFault::Bus(CanErrorKind::Overrun)));
        }
        n.rx.pop_front()
    }

    /// The fault-confinement state of `node`.
    pub fn bus_state(&self, node: NodeHandle) -> BusState {
        self.nodes[node.0].state
    }

    /// The error counters (TEC, REC) of `node`.
    pub fn error_counters(&self, node: NodeHandle) -> (u32, u32) {
        let n = &self.nodes[node.0];
        (n.tec, n.rec)
    }

    /// Forces `node` bus-off now (a transceiver fault, say); its transmit queue is cleared.
    pub fn force_bus_off(&mut self, node: NodeHandle) {
        let n = &mut self.nodes[node.0];
        if n.state != BusState::BusOff {
            n.tec = 256;
            n.tx.clear();
            n.update_state();
            self.stats.counters.bus_offs += 1;
        }
    }

    /// Restarts a bus-off `node`: it rejoins after the recovery sequence (128 × 11 bits).
    pub fn restart(&mut self, node: NodeHandle) {
        let at = self.now + timing::bits_ns(BUS_OFF_RECOVERY_BITS, self.cfg.bit_rate);
        let n = &mut self.nodes[node.0];
        if n.state == BusState::BusOff && n.rejoin_at.is_none() {
            n.rejoin_at = Some(at);
        }
    }

    /// Cuts (or reconnects) `node`'s transmit line: its frames vanish, it still receives.
    pub fn set_disconnected(&mut self, node: NodeHandle, cut: bool) {
        self.nodes[node.0].disconnected = cut;
    }

    /// Puts an error frame on the bus at `at` (it destroys a frame in flight then).
    pub fn inject_error_frame(&mut self, at: Nanos) {
        let q = &mut self.faults.error_frames;
        let pos = q.iter().position(|&t| t > at).unwrap_or(q.len());
        q.insert(pos, at);
    }

    /// When something next happens on the bus (a frame ends or starts, an error frame, a
    /// node rejoins); `Nanos::MAX` when nothing will.
    pub fn next_event(&self) -> Nanos {
        if let Some(f) = &self.in_flight {
            return f.end;
        }
        let start = self
            .nodes
            .iter()
            .filter(|n| n.state != BusState::BusOff)
            .filter_map(|n| n.tx.front().map(|&(_, q)| q.max(self.free_at)))
            .min();
        let rejoin = self.nodes.iter().filter_map(|n| n.rejoin_at).min();
        let error = self
            .faults
            .error_frames
            .front()
            .map(|&t| t.max(self.free_at));
        [start, rejoin, error]
            .into_iter()
            .flatten()
            .min()
            .unwrap_or(Nanos::MAX)
    }

    /// Advances the bus to `t`: frames finish and are delivered, new ones win arbitration.
    pub fn step_to(&mut self, t: Nanos) {
        loop {
            let next = self.next_event();
            if next > t {
                break;
            }
            self.now = self.now.max(next);
            if let Some(f) = self.in_flight.take() {
                self.finish(f);
                continue;
            }
            self.rejoin_due();
            if self
                .faults
                .error_frames
                .front()
                .is_some_and(|&e| e.max(self.free_at) <= self.now)
            {
                self.faults.error_frames.pop_front();
                self.idle_error_frame();
                continue;
            }
            self.arbitrate();
        }
        self.now = self.now.max(t);
    }

    fn rejoin_due(&mut self) {
        for n in &mut self.nodes {
            if n.rejoin_at.is_some_and(|at| at <= self.now) {
                n.rejoin_at = None;
                n.tec = 0;
                n.rec = 0;
                n.state = BusState::ErrorActive;
                let _ = n.push_rx(Err(CanFault::Restarted));
            }
        }
    }

    fn idle_error_frame(&mut self) {
        let start = self.now;
        let end = start + timing::bits_ns(ERROR_FRAME_BITS, self.cfg.bit_rate);
        self.stats.counters.error_frames += 1;
        self.stats.busy(start, end);
        for n in self
            .nodes
            .iter_mut()
            .filter(|n| n.state != BusState::BusOff)
        {
            n.rec += 1;
            let _ = n.push_rx(Err(CanFault::Bus(CanErrorKind::Form)));
            n.update_state();
        }
        self.free_at = end;
    }

    fn arbitrate(&mut self) {
        let now = self.now;
        let winner = self
            .nodes
            .iter()
            .enumerate()
            .filter(|(_, n)| n.state != BusState::BusOff)
            .filter_map(|(i, n)| {
                n.tx.front()
                    .filter(|&&(_, q)| q <= now)
                    .map(|&(f, q)| (priority(&f), i, f, q))
            })
            .min_by_key(|&(p, i, _, _)| (p, i));
        let Some((_, node, frame, queued)) = winner else {
            return;
        };
        let bits = timing::frame_bits(&frame);
        let mut end = now + timing::bits_ns(bits, self.cfg.bit_rate);
        let mut fate = if self
            .rng
            .random_bool(self.faults.corrupt_probability.clamp(0.0, 1.0))
        {
            Fate::Corrupted
        } else if self
            .rng
            .random_bool(self.faults.drop_probability.clamp(0.0, 1.0))
        {
            Fate::Dropped
        } else {
            Fate::Delivered
        };
        if let Some(&e) = self.faults.error_frames.front()
            && e < end
        {
            self.faults.error_frames.pop_front();
            fate = Fate::Corrupted;
            end = e.max(now);
        }
        if matches!(fate, Fate::Corrupted) {
            end += timing::bits_ns(ERROR_FRAME_BITS, self.cfg.bit_rate);
        }
        self.in_flight = Some(InFlight {
            node,
            frame,
            queued,
            start: now,
            end,
            bits,
            fate,
        });
    }

    fn finish(&mut self, f: InFlight) {
        self.free_at = f.end;
        self.stats.busy(f.start, f.end);
        match f.fate {
            Fate::Delivered | Fate::Dropped => {
                let sender = &mut self.nodes[f.node];
                sender.tx.pop_front();
                sender.tec = sender.tec.saturating_sub(1);
                sender.update_state();
                if matches!(f.fate, Fate::Dropped) {
                    self.stats.counters.dropped += 1;
                    return;
                }
                self.stats
                    .delivered(f.node, &f.frame, f.bits, f.queued, f.end);
                for (i, n) in self.nodes.iter_mut().enumerate() {
                    if i == f.node || n.state == BusState::BusOff {
                        continue;
                    }
                    n.rec = n.rec.saturating_sub(1);
                    if !n.push_rx(Ok((f.frame, f.end))) {
                        self.stats.counters.overruns += 1;
                    }
                }
            }
            Fate::Corrupted => {
                self.stats.counters.corrupted += 1;
                self.stats.counters.error_frames += 1;
                for (i, n) in self.nodes.iter_mut().enumerate() {
                    if n.state == BusState::BusOff {
                        continue;
                    }
                    if i == f.node {
                        // The frame stays queued: the controller sends it again.
                        n.tec += 8;
                        if n.tec > 255 {
                            n.tx.clear();
                            self.stats.counters.bus_offs += 1;
                        }
                    } else {
                        n.rec += 1;
                        let _ = n.push_rx(Err(CanFault::Bus(CanErrorKind::Crc)));
                    }
                    n.update_state();
                }
            }
        }
    }
}
