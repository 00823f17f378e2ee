//! What the bridge did with each service's messages, for the log and `--json` on exit.

use std::collections::BTreeMap;

use serde::Serialize;

/// One service's counts since start.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Counters {
    /// Messages that went across (to Zenoh for out, to iceoryx2 for in).
    pub forwarded: u64,
    /// Out: messages dropped by the rate limit (or superseded by a newer one in the same poll).
    pub rate_dropped: u64,
    /// Messages dropped because the simulated link was down.
    pub gated: u64,
    /// Messages refused: in, JSON that does not parse or a message that is not valid; out, a
    /// camera frame whose size fields exceed its buffer.
    pub refused: u64,
    /// In: messages dropped because the bridge's queue was full.
    pub queue_full: u64,
    /// Messages the transport did not take (a send error, logged).
    pub send_failed: u64,
    /// Out: bytes put on Zenoh (payload and attachment).
    pub bytes_out: u64,
    /// In: payload bytes received from Zenoh.
    pub bytes_in: u64,
}

/// The state of the link gate.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct GateReport {
    /// RadioSamples read.
    pub samples: u64,
    /// Whether the newest said connected.
    pub connected: bool,
    /// How often the gate changed from open to closed.
    pub closed: u64,
}

/// Everything the bridge counted, one JSON object on exit.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Report {
    /// The robot.
    pub robot: String,
    /// Run time, s.
    pub seconds: f64,
    /// The gate, when the bridge file has `[link] gate`.
    pub gate: Option<GateReport>,
    /// Per out service.
    pub out: BTreeMap<String, Counters>,
    /// Per in service.
    #[serde(rename = "in")]
    pub inbound: BTreeMap<String, Counters>,
}
