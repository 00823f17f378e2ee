//! `onboard replay`: runs a record's inputs through the same tasks and compares every output.

use std::path::Path;
use std::process::ExitCode;

use controller::record::{RecordReader, replay};

use crate::error::CliError;

/// Exit 0 when identical, 1 when an output differs, 2 when the record is unreadable.
pub fn run(path: &Path, json: bool) -> Result<ExitCode, CliError> {
    let mut reader = RecordReader::open(path)?;
    let report = replay(&mut reader)?;
    eprintln!(
        "replay {}: {} cycles of mission {:?}, {}",
        path.display(),
        report.cycles,
        reader.header.mission,
        match report.first_differing_cycle {
            None => "every output bit-identical".to_string(),
            Some(c) => format!(
                "{} cycles differ, the first is cycle {c}",
                report.differing_cycles
            ),
        }
    );
    if let Some(t) = &report.truncated {
        eprintln!("warning: {t}; the frames before it were replayed");
    }
    if json {
        match serde_json::to_string(&report) {
            Ok(s) => println!("{s}"),
            Err(e) => return Err(CliError::Runtime(format!("report not serialisable: {e}"))),
        }
    }
    Ok(crate::error::outcome(report.identical && report.cycles > 0))
}
