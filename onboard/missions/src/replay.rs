//! `onboard replay`: every section of a record through the same tasks, each output compared.

use std::path::Path;

use runtime::record::{RecordReader, replay};
use tasks::AnyTask;

use crate::error::MissionError;

/// True when every output of every section was bit-identical; an unreadable or corrupt record
/// is an error (exit 2) naming the block and its byte offset.
pub fn run(path: &Path, json: bool) -> Result<bool, MissionError> {
    let mut reader = RecordReader::open(path)?;
    let report = replay::<AnyTask>(&mut reader)?;
    for s in &report.sections {
        eprintln!(
            "replay {} section {:?}: {} cycles, {}",
            path.display(),
            s.run,
            s.cycles,
            match (s.first_differing_cycle, &s.first_differing_slot) {
                (None, _) => "every output bit-identical".to_string(),
                (Some(c), slot) => format!(
                    "{} cycles differ, the first is cycle {c} ({})",
                    s.differing_cycles,
                    slot.as_deref().unwrap_or("?")
                ),
            }
        );
    }
    if report.sections.is_empty() {
        eprintln!("replay {}: the record holds no section", path.display());
    }
    if let Some(t) = &report.truncated {
        eprintln!("warning: {t}; the frames before it were replayed");
    }
    if json {
        let s = serde_json::to_string(&report)
            .map_err(|e| MissionError::Runtime(format!("report not serialisable: {e}")))?;
        println!("{s}");
    }
    Ok(report.identical && report.cycles > 0)
}
