//! The tactile mission kinds (§1.3.2): `explore` (annex D: active tactile exploration of a
//! table) and `deform` (annex E: the deformability map of foams). Both touch through the CAN
//! path: the arm graph of the robot file in the one control loop, the real drivers on the
//! simulated bus, one lock-step run per touch ([`probe`]).

pub mod cloud;
pub mod deform;
pub mod explore;
pub mod link;
pub mod pictures;
pub mod probe;
pub mod report;

use std::path::PathBuf;

use crate::error::MissionError;
use crate::kinds::ugv::MissionFiles;
use crate::run_sim::SimOptions;

/// The mission's `[key]` section, or the usage error naming it.
fn section<'a, T>(
    files: &MissionFiles,
    section: Option<&'a T>,
    key: &str,
) -> Result<&'a T, MissionError> {
    section.ok_or_else(|| {
        MissionError::Usage(format!(
            "{}: key `{key}`: a mission of kind {key} needs a [{key}] section",
            files.mission_path.display()
        ))
    })
}

/// The folder of `--out`, created; `None` without it (then nothing is written).
fn out_folder(files: &MissionFiles, o: &SimOptions) -> Result<Option<PathBuf>, MissionError> {
    o.out
        .as_deref()
        .map(|d| crate::paths::out_dir(Some(d), &files.mission.name))
        .transpose()
}
