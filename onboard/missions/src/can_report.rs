//! The CANopen drive base's figures in a mission's report: the simulated bus (load, latency,
//! faults injected) and what the base counted (faults by name, recoveries, cycles from a
//! fault's detection to both tracks stopped).

use std::collections::BTreeMap;

use drivers::tracks::{BaseFault, BaseReport};
use serde::Serialize;
use sim_hal::tracks::BusFigures;

/// The `can` object of a mission's JSON.
#[derive(Debug, Clone, Serialize)]
pub struct CanReport {
    /// Bit rate, bit/s.
    pub bit_rate: u32,
    /// Mean bus load over the run (0..1).
    pub bus_load_mean: f64,
    /// Frame latency, queued to delivered, 99th percentile, µs.
    pub latency_p99_us: f64,
    /// Longest frame latency, µs.
    pub latency_max_us: f64,
    /// Frames delivered on the bus.
    pub frames: u64,
    /// Frames the fault script corrupted.
    pub corrupted_frames: u64,
    /// Error frames on the bus.
    pub error_frames: u64,
    /// Bus-offs on the bus.
    pub bus_offs: u64,
    /// Faults the base detected, by name (only those seen).
    pub faults: BTreeMap<&'static str, u32>,
    /// Faults detected, all names.
    pub faults_total: u32,
    /// Faults the base recovered from.
    pub recoveries: u32,
    /// A fault that outlived every recovery.
    pub latched: Option<&'static str>,
    /// Most cycles from a fault's detection to both tracks commanded to stop.
    pub detect_to_stop_cycles_max: u64,
    /// Bus errors the base saw (corrupted frames, error frames).
    pub bus_errors_seen: u64,
    /// Frames the base received and sent.
    pub frames_rx: u64,
    /// Frames the base sent.
    pub frames_tx: u64,
}

impl CanReport {
    /// The report of a run from the bus's figures and the base's counters.
    pub fn new(bus: BusFigures, base: BaseReport) -> Self {
        let faults: BTreeMap<&'static str, u32> = BaseFault::ALL
            .iter()
            .filter(|f| base.faults[**f as usize] > 0)
            .map(|f| (f.name(), base.faults[*f as usize]))
            .collect();
        Self {
            bit_rate: bus.bit_rate,
            bus_load_mean: bus.load_mean,
            latency_p99_us: bus.latency_p99_ns as f64 * 1e-3,
            latency_max_us: bus.latency_max_ns as f64 * 1e-3,
            frames: bus.frames,
            corrupted_frames: bus.corrupted,
            error_frames: bus.error_frames,
            bus_offs: bus.bus_offs,
            faults_total: base.faults.iter().sum(),
            faults,
            recoveries: base.recoveries,
            latched: base.latched.map(BaseFault::name),
            detect_to_stop_cycles_max: base.detect_to_stop_cycles_max,
            bus_errors_seen: base.bus_errors,
            frames_rx: base.frames_rx,
            frames_tx: base.frames_tx,
        }
    }

    /// One summary line.
    pub fn summary(&self) -> String {
        let faults: Vec<String> = self
            .faults
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        format!(
            "CAN {} kbit/s: load {:.1} %, latency p99 {:.0} µs, {} frames ({} corrupted); faults: {}; {} recovered{}; stop within {} cycles",
            self.bit_rate / 1000,
            self.bus_load_mean * 100.0,
            self.latency_p99_us,
            self.frames,
            self.corrupted_frames,
            if faults.is_empty() {
                "none".into()
            } else {
                faults.join(", ")
            },
            self.recoveries,
            self.latched
                .map_or(String::new(), |l| format!(", {l} latched")),
            self.detect_to_stop_cycles_max
        )
    }
}
