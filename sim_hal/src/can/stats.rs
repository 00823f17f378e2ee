//! What the simulated bus measures: frames and errors counted, bus load (the fraction of time
//! the bus is busy over a sliding window), frame latency (queued at the sender to received),
//! and a running hash of every delivered frame for determinism checks.

use std::collections::VecDeque;

use hal::Nanos;
use hal::can::CanFrame;

/// Latency histogram resolution and range: 1 µs buckets up to 20 ms (our choice: a frame that
/// waits longer than two 100 Hz cycles is late however it is counted; beyond is one bucket).
const LATENCY_BUCKET_NS: Nanos = 1_000;
const LATENCY_BUCKETS: usize = 20_000;

/// Busy intervals kept for the load window: at 1 Mbit/s the shortest frame is 47 µs, so 4096
/// intervals cover a window of up to 190 ms.
const MAX_INTERVALS: usize = 4096;

/// Counters of the bus.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BusCounters {
    /// Frames delivered.
    pub frames: u64,
    /// Bits of delivered frames (stuffing and intermission included).
    pub bits: u64,
    /// Frames lost (sent, received by nobody).
    pub dropped: u64,
    /// Frames destroyed by an error and sent again.
    pub corrupted: u64,
    /// Error frames (injected, or following a corrupted frame).
    pub error_frames: u64,
    /// Frames a full receive queue could not take.
    pub overruns: u64,
    /// Nodes that went bus-off.
    pub bus_offs: u64,
}

/// The bus's measurements.
#[derive(Debug, Clone)]
pub struct BusStats {
    /// Counters.
    pub counters: BusCounters,
    busy_total_ns: Nanos,
    window_ns: Nanos,
    intervals: VecDeque<(Nanos, Nanos)>,
    latency: Vec<u64>,
    latency_max_ns: Nanos,
    hash: u64,
}

impl BusStats {
    /// Measurements with a load window of `window_ns`.
    pub fn new(window_ns: Nanos) -> Self {
        Self {
            counters: BusCounters::default(),
            busy_total_ns: 0,
            window_ns: window_ns.max(1),
            intervals: VecDeque::with_capacity(MAX_INTERVALS),
            latency: vec![0; LATENCY_BUCKETS + 1],
            latency_max_ns: 0,
            hash: 0xcbf2_9ce4_8422_2325,
        }
    }

    /// The bus was busy from `start` to `end`.
    pub fn busy(&mut self, start: Nanos, end: Nanos) {
        self.busy_total_ns += end - start;
        if self.intervals.len() == MAX_INTERVALS {
            self.intervals.pop_front();
        }
        self.intervals.push_back((start, end));
        while self
            .intervals
            .front()
            .is_some_and(|&(_, e)| e + self.window_ns < end)
        {
            self.intervals.pop_front();
        }
    }

    /// A frame from `node` was delivered at `end` after waiting since `queued`.
    pub fn delivered(&mut self, node: usize, f: &CanFrame, bits: u32, queued: Nanos, end: Nanos) {
        self.counters.frames += 1;
        self.counters.bits += u64::from(bits);
        let lat = end - queued;
        self.latency_max_ns = self.latency_max_ns.max(lat);
        let bucket = ((lat / LATENCY_BUCKET_NS) as usize).min(LATENCY_BUCKETS);
        self.latency[bucket] += 1;
        // FNV-1a over time, sender and frame: equal hashes mean equal traffic, bit for bit.
        let mut mix = |bytes: &[u8]| {
            for &b in bytes {
                self.hash ^= u64::from(b);
                self.hash = self.hash.wrapping_mul(0x100_0000_01b3);
            }
        };
        mix(&end.to_le_bytes());
        mix(&(node as u32).to_le_bytes());
        mix(&f.raw_id().to_le_bytes());
        mix(f.data());
    }

    /// The fraction of time the bus was busy over the window ending at `now`.
    pub fn load(&self, now: Nanos) -> f64 {
        let from = now.saturating_sub(self.window_ns);
        let busy: Nanos = self
            .intervals
            .iter()
            .map(|&(s, e)| e.min(now).saturating_sub(s.max(from)))
            .sum();
        busy as f64 / (now - from).max(1) as f64
    }

    /// The fraction of time the bus was busy since time 0.
    pub fn mean_load(&self, now: Nanos) -> f64 {
        self.busy_total_ns as f64 / now.max(1) as f64
    }

    /// The latency below which a fraction `p` of the frames were delivered (to 1 µs).
    pub fn latency_percentile(&self, p: f64) -> Option<Nanos> {
        let total: u64 = self.latency.iter().sum();
        if total == 0 {
            return None;
        }
        let rank = ((total as f64 * p.clamp(0.0, 1.0)).ceil() as u64).max(1);
        let mut seen = 0;
        for (i, &n) in self.latency.iter().enumerate() {
            seen += n;
            if seen >= rank {
                return Some(((i as Nanos + 1) * LATENCY_BUCKET_NS).min(self.latency_max_ns));
            }
        }
        Some(self.latency_max_ns)
    }

    /// The longest latency seen.
    pub fn latency_max(&self) -> Nanos {
        self.latency_max_ns
    }

    /// The running hash of every delivered frame, its time and its sender.
    pub fn trace_hash(&self) -> u64 {
        self.hash
    }
}
