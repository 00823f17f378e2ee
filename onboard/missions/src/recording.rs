//! A mission's record: one file, one section per run or phase (RCAMP's two runs of two phases,
//! the three runs of the DoA evaluation), every section replayable by `onboard replay`.

use std::path::{Path, PathBuf};

use hal::Clock;
use runtime::record::{RecordSink, SectionHeader};

use crate::driver::Loop;
use crate::error::MissionError;
use crate::report::RecordInfo;

/// A record being written across the runs of a mission.
pub struct Recording {
    path: PathBuf,
    sink: Option<RecordSink>,
    mission: String,
    seed: u64,
}

impl Recording {
    /// Creates the record at `path` before anything runs (a path that cannot be written is
    /// refused up front, not found out after the mission).
    pub fn create(path: &Path, mission: &settings::MissionConfig) -> Result<Self, MissionError> {
        Ok(Self {
            path: path.to_path_buf(),
            sink: Some(RecordSink::create(path)?),
            mission: mission.name.clone(),
            seed: mission.seed,
        })
    }

    /// Records `lp`'s cycles from now on as section `run` of robot `robot`.
    pub fn attach<C: Clock>(
        &mut self,
        lp: &mut Loop<C>,
        run: &str,
        robot: &str,
    ) -> Result<(), MissionError> {
        let Some(sink) = self.sink.take() else {
            return Err(MissionError::Runtime(format!(
                "{}: the record was lost between runs",
                self.path.display()
            )));
        };
        lp.record_into(
            sink,
            SectionHeader {
                mission: self.mission.clone(),
                run: run.to_string(),
                seed: self.seed,
                robot: robot.to_string(),
                graph: runtime::graph::GraphDescription {
                    period_ns: 0,
                    tasks: Vec::new(),
                    sources: Vec::new(),
                    sinks: Vec::new(),
                },
            },
        )?;
        Ok(())
    }

    /// Takes the record back from a loop that has shut down.
    pub fn detach(&mut self, sink: Option<RecordSink>) {
        if sink.is_some() {
            self.sink = sink;
        }
    }

    /// Writes everything and says what the file holds.
    pub fn finish(self) -> Result<RecordInfo, MissionError> {
        let Some(sink) = self.sink else {
            return Err(MissionError::Runtime(format!(
                "{}: the record was lost before it was finished",
                self.path.display()
            )));
        };
        let s = sink.finish()?;
        Ok(RecordInfo {
            path: self.path.display().to_string(),
            frames: s.frames,
            dropped: s.dropped,
            sections: s.sections,
        })
    }
}

/// Starts `path`'s record if one was asked for.
pub fn create(
    path: Option<&Path>,
    mission: &settings::MissionConfig,
) -> Result<Option<Recording>, MissionError> {
    path.map(|p| Recording::create(p, mission)).transpose()
}
