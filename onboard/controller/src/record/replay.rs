//! Replay: the same tasks on a record's inputs, output by output.

use serde::Serialize;

use super::codec::{Frame, decode_frame, encode_outputs_only};
use super::file::{RecordError, RecordReader};
use crate::events::EventBuffer;
use crate::runtime::{LoopStats, Stopwatch};
use crate::ugv::{UgvOutputs, UgvTasks};

/// The outcome of a replay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    /// Cycles replayed.
    pub cycles: u64,
    /// Every output was bit-identical.
    pub identical: bool,
    /// The first cycle whose outputs differ.
    pub first_differing_cycle: Option<u64>,
    /// Cycles that differ.
    pub differing_cycles: u64,
    /// Why the record ended early, if it did (earlier frames were still replayed).
    pub truncated: Option<String>,
}

/// Replay needs no timing: a stopwatch that stands still.
struct StillWatch;

impl Stopwatch for StillWatch {
    fn now_ns(&self) -> u64 {
        0
    }
}

/// Replays `reader` through fresh tasks built from its header.
pub fn replay(reader: &mut RecordReader) -> Result<ReplayReport, RecordError> {
    let mut tasks = UgvTasks::new(&reader.header.tasks);
    let mut stats = LoopStats::default();
    let mut events = EventBuffer::default();
    let mut outputs = UgvOutputs::default();
    let mut encoded = Frame::new();
    let mut report = ReplayReport {
        cycles: 0,
        identical: true,
        first_differing_cycle: None,
        differing_cycles: 0,
        truncated: None,
    };
    loop {
        let frame = match reader.next_frame() {
            Ok(Some(f)) => f,
            Ok(None) => break,
            Err(e @ RecordError::Frame { .. }) => {
                report.truncated = Some(e.to_string());
                break;
            }
            Err(e) => return Err(e),
        };
        let (inputs, outputs_at) = match decode_frame(frame) {
            Ok(d) => d,
            Err(e) => {
                report.truncated = Some(format!("frame {}: {e}", report.cycles));
                break;
            }
        };
        let recorded = &frame[outputs_at..];
        tasks.process(&inputs, &mut outputs, &mut events, &mut stats, &StillWatch);
        events.clear();
        let same = encode_outputs_only(&outputs, &mut encoded) && encoded.as_slice() == recorded;
        if !same {
            report.identical = false;
            report.differing_cycles += 1;
            report.first_differing_cycle.get_or_insert(report.cycles);
        }
        report.cycles += 1;
    }
    Ok(report)
}
