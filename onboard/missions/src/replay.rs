//! `onboard replay`: every section of a record through the same tasks, each output compared.

use std::path::Path;

use runtime::record::{RecordReadError, RecordReader, replay};
use tasks::AnyTask;

use crate::error::MissionError;

/// True when every output of every section was bit-identical; an unreadable or corrupt record,
/// or one with no complete frame to compare, is an error (exit 2) naming the block, the frame
/// and its byte offset. A cut-off tail is a warning: the complete frames before it are replayed.
pub fn run(path: &Path, json: bool) -> Result<bool, MissionError> {
    let mut reader = RecordReader::open(path)?;
    let report = replay::<AnyTask>(&mut reader)?;
    if report.cycles == 0 {
        // Nothing was compared: never report that as identical.
        let reason = match (&report.truncated, report.sections.is_empty()) {
            (Some(t), _) => format!("the first frame is incomplete ({t})"),
            (None, true) => "the record holds no section".to_string(),
            (None, false) => "the record holds no frame".to_string(),
        };
        return Err(RecordReadError::Empty {
            path: path.to_path_buf(),
            reason,
        }
        .into());
    }
    if let Some(t) = &report.truncated {
        eprintln!(
            "warning: {}: {t}; those frames were replayed",
            path.display()
        );
    }
    for s in &report.sections {
        eprintln!(
            "replay {} section {:?}: {} cycles, {}",
            path.display(),
            s.run,
            s.cycles,
            match (s.first_differing_cycle, &s.first_differing_slot) {
                _ if s.cycles == 0 => "no frame: nothing compared".to_string(),
                (None, _) => "every output bit-identical".to_string(),
                (Some(c), slot) => format!(
                    "{} cycles differ, the first is cycle {c} ({})",
                    s.differing_cycles,
                    slot.as_deref().unwrap_or("?")
                ),
            }
        );
    }
    if json {
        let s = serde_json::to_string(&report)
            .map_err(|e| MissionError::Runtime(format!("report not serialisable: {e}")))?;
        println!("{s}");
    }
    Ok(report.identical)
}
