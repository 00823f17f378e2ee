//! `onboard sim`: a mission of any kind in lock-step, with the options every kind honours or
//! refuses up front (before anything runs).

use std::path::{Path, PathBuf};

use settings::mission::MissionKind;

use crate::error::MissionError;
use crate::kinds::ugv::{MissionFiles, kind_name};
use crate::kinds::{
    arm_touch, doa_eval, formation_carry, formation_distributed, mav_pick, navigation, rcamp,
    registration, tactile, teleop, xview,
};

/// What `onboard sim` was asked for besides the mission.
#[derive(Debug, Clone, Default)]
pub struct SimOptions {
    /// Print one JSON object with the figures as the last line of stdout.
    pub json: bool,
    /// Record every cycle of every run into this file.
    pub record: Option<PathBuf>,
    /// Draw the world, the plans and the driven paths into this file (SVG or PNG).
    pub svg: Option<PathBuf>,
    /// Folder for the pictures and logs of an rcamp, xview or registration mission.
    pub out: Option<PathBuf>,
}

/// A picture asked for, its file checked writable before the mission runs (so a bad path does
/// not cost the run and its report).
pub struct PictureTarget {
    path: PathBuf,
}

impl PictureTarget {
    /// Checks `path`: its format is one we write and the file can be created.
    pub fn open(path: Option<&Path>) -> Result<Option<Self>, MissionError> {
        let Some(p) = path else { return Ok(None) };
        if pictures::Format::of(p).is_none() {
            return Err(MissionError::Usage(format!(
                "{}: pictures are written as .svg or .png",
                p.display()
            )));
        }
        std::fs::File::create(p)
            .map_err(|e| MissionError::Usage(format!("{}: cannot write: {e}", p.display())))?;
        Ok(Some(Self {
            path: p.to_path_buf(),
        }))
    }

    /// Writes `picture` to the file.
    pub fn write(&self, picture: &impl pictures::Picture) -> Result<(), MissionError> {
        pictures::write(&self.path, picture).map_err(|e| MissionError::Runtime(e.to_string()))?;
        eprintln!("picture written to {}", self.path.display());
        Ok(())
    }
}

/// Runs the mission at `mission_path`; true when it succeeded.
pub fn run(mission_path: &Path, o: &SimOptions) -> Result<bool, MissionError> {
    crate::signals::install();
    let files = MissionFiles::load(mission_path)?;
    let kind = files.mission.kind;
    if o.out.is_some()
        && !matches!(
            kind,
            MissionKind::Rcamp
                | MissionKind::Xview
                | MissionKind::Registration
                | MissionKind::Explore
                | MissionKind::Deform
        )
    {
        return Err(MissionError::Usage(format!(
            "--out: only rcamp, xview, registration, explore and deform missions write \
             pictures and logs to a folder; {} is of kind {}",
            mission_path.display(),
            kind_name(kind)
        )));
    }
    if o.svg.is_some()
        && matches!(
            kind,
            MissionKind::ArmTouch
                | MissionKind::FormationCarryDistributed
                | MissionKind::MavPick
                | MissionKind::Teleop
                | MissionKind::Xview
                | MissionKind::Registration
                | MissionKind::Explore
                | MissionKind::Deform
        )
    {
        return Err(MissionError::Usage(format!(
            "--svg: {} is of kind {}, which draws no picture",
            mission_path.display(),
            kind_name(kind)
        )));
    }
    let picture = PictureTarget::open(o.svg.as_deref())?;
    match kind {
        MissionKind::UgvNavigation => {
            let run = navigation::run(&files, o.record.as_deref())?;
            if let Some(p) = &picture {
                p.write(&pictures::mission_picture(
                    &files.mission,
                    files.robot.geometry.radius_m,
                    &run.trace,
                ))?;
            }
            run.report.print(o.json);
            Ok(run.report.success)
        }
        MissionKind::DoaEvaluation => doa_eval::run(&files, o, picture.as_ref()),
        MissionKind::Rcamp => rcamp::run(&files, o, picture.as_ref()),
        MissionKind::FormationCarry => formation_carry::run(&files, o, picture.as_ref()),
        MissionKind::FormationCarryDistributed => {
            formation_distributed::coordinator::run(&files, o)
        }
        MissionKind::ArmTouch => arm_touch::run(&files, o),
        MissionKind::Explore => tactile::explore::run(&files, o),
        MissionKind::Deform => tactile::deform::run(&files, o),
        MissionKind::Teleop => teleop::run(&files, o),
        MissionKind::MavPick => mav_pick::run(&files, o),
        MissionKind::Xview => {
            if o.record.is_some() {
                return Err(MissionError::Usage(format!(
                    "--record: {} is of kind xview, which runs offline with no control loop \
                     to record",
                    mission_path.display()
                )));
            }
            xview::run(&files, o)
        }
        MissionKind::Registration => {
            if o.record.is_some() {
                return Err(MissionError::Usage(format!(
                    "--record: {} is of kind registration, which runs offline with no control \
                     loop to record",
                    mission_path.display()
                )));
            }
            registration::run(&files, o)
        }
    }
}
