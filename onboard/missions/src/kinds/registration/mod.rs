//! `onboard sim MISSION` for a `registration` mission: annex F's UAV–UGV map registration,
//! offline on the simulated site (no control loop: registration is a planner-side algorithm).
//! Trial i draws seed `seed + i`: a new site, the UAV's reconstruction (noise, holes, scale
//! error, its own frame) and the UGV's run. Each realization in each set-up registers the
//! growing sub-map in every trial, size after size, until one size registers reliably (table
//! II); the report scores every estimate against the simulator's truth and times each stage
//! (table III). The pictures go to `--out` (default `runs/<mission>`).

pub mod pictures;
pub mod report;
pub mod sweep;

use std::time::Instant;

use ::registration::{Method, PointCloud, RegistrationOptions, register};
use report::RegistrationReport;
use settings::registration::RegistrationMission;
use sim_hal::site::SiteKind;
use sim_hal::site::ugv::Setup;
use sweep::Trial;

use super::ugv::MissionFiles;
use crate::error::MissionError;
use crate::run_sim::SimOptions;

/// Runs the mission and prints its figures; true when every target it measured was met.
pub fn run(files: &MissionFiles, o: &SimOptions) -> Result<bool, MissionError> {
    let report = evaluate(files, o)?;
    report.print(o.json);
    Ok(report.success)
}

/// The realizations and set-ups named in the mission, refused with the valid names when one is
/// unknown.
pub fn plan(m: &RegistrationMission) -> Result<(Vec<Method>, Vec<Setup>), MissionError> {
    let methods = m
        .methods
        .iter()
        .map(|s| {
            s.parse::<Method>()
                .map_err(|e| MissionError::Usage(format!("[registration] methods: {e}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let setups = m
        .setups
        .iter()
        .map(|s| {
            Setup::ALL
                .into_iter()
                .find(|x| x.name() == s)
                .ok_or_else(|| MissionError::Usage(format!("[registration] setups: {s:?}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((methods, setups))
}

/// Draws the trials and refuses a size larger than the shortest run.
pub fn trials(mission_seed: u64, m: &RegistrationMission) -> Result<Vec<Trial>, MissionError> {
    let kind = if m.site == "indoor" {
        SiteKind::Indoor
    } else {
        SiteKind::Outdoor
    };
    let mut out = Vec::with_capacity(m.trials as usize);
    for i in 0..m.trials {
        let trial = Trial::draw(kind, m.scanner, mission_seed.wrapping_add(u64::from(i)));
        let largest = m.scans.last().copied().unwrap_or(0) as usize;
        if trial.run.scans.len() < largest {
            return Err(MissionError::Usage(format!(
                "[registration] scans: {largest} scans asked, but the run of trial seed {} \
                 has {}",
                trial.seed,
                trial.run.scans.len()
            )));
        }
        log::info!(
            "trial seed {}: UAV map {} points, UGV run {} scans",
            trial.seed,
            trial.uav.points.len(),
            trial.run.scans.len()
        );
        out.push(trial);
    }
    Ok(out)
}

/// Runs every realization in every set-up and draws the pictures.
pub fn evaluate(files: &MissionFiles, o: &SimOptions) -> Result<RegistrationReport, MissionError> {
    let mission = &files.mission;
    let m = mission.registration.clone().ok_or_else(|| {
        MissionError::Usage(format!(
            "{}: key `registration`: a registration mission needs a [registration] section",
            files.mission_path.display()
        ))
    })?;
    let (methods, setups) = plan(&m)?;
    let out = crate::paths::out_dir(o.out.as_deref(), &mission.name)?;
    let wall = Instant::now();
    let trials = trials(mission.seed, &m)?;
    let mut sweeps = Vec::new();
    for &method in &methods {
        for &setup in &setups {
            let s = sweep::sweep(&m, method, setup, &trials, &crate::signals::stop_requested);
            let stopped = !s.complete;
            sweeps.push((method, setup, s));
            if stopped {
                log::warn!("stopped during {method} {}", setup.name());
                break;
            }
        }
        if crate::signals::stop_requested() {
            break;
        }
    }
    let mut report = RegistrationReport::of(
        &mission.name,
        mission.seed,
        &m,
        sweeps,
        wall.elapsed().as_secs_f64(),
    );
    let mut written = Vec::new();
    for setup in &setups {
        written.extend(pictures::error_curves(
            &mission.name,
            setup.name(),
            &report.cells,
            &out,
        )?);
    }
    // One registered sub-map: the first trial, the last cell run, at its smallest reliable
    // size (or its largest tried), registered again as in the sweep (the same seed: the same
    // result).
    if let (Some(cell), Some(trial)) = (report.cells.last(), trials.first()) {
        let size = cell
            .min_scans
            .or_else(|| cell.sizes.last().map(|s| s.scans));
        let setup = Setup::ALL.into_iter().find(|s| s.name() == cell.setup);
        if let (Some(n), Some(setup)) = (size, setup) {
            let (source, target) = trial.clouds(setup, n, m.crop_margin_m);
            let options = RegistrationOptions {
                method: cell.method,
                seed: trial.seed,
                ..RegistrationOptions::default()
            };
            match register(
                &PointCloud::from_points(&source),
                &PointCloud::from_points(&target),
                &options,
            ) {
                Ok(r) => written.extend(pictures::aligned(
                    &format!(
                        "{}, {} {}, {n} scans, seed {}",
                        mission.name,
                        cell.method,
                        setup.name(),
                        trial.seed
                    ),
                    &source,
                    &target,
                    &r,
                    &out,
                )?),
                Err(e) => log::warn!("no aligned-cloud pictures: the registration failed: {e}"),
            }
        }
    }
    report.pictures = written;
    report.wall_time_s = wall.elapsed().as_secs_f64();
    Ok(report)
}
