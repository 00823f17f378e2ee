//! `onboard sim MISSION` for an `xview` mission: X-View semantic localization (annex G), trial
//! after trial, offline on the simulated district (no control loop: X-View is a planner-side
//! algorithm). Trial i runs seed `seed + i`: a new district, route and query stretch, and noise
//! drawn from the mission's ranges. The report scores every estimate against the simulator's
//! truth; the pictures go to `--out` (default `runs/<mission>`).

pub mod pictures;
pub mod process;
pub mod report;
pub mod run;
pub mod setup;

use std::time::Instant;

use report::XviewReport;
use settings::xview::XviewPlanner;
use xview::XView;

use super::ugv::MissionFiles;
use crate::error::MissionError;
use crate::run_sim::SimOptions;

/// Runs the mission and prints its figures; true when it met the targets.
pub fn run(files: &MissionFiles, o: &SimOptions) -> Result<bool, MissionError> {
    let report = evaluate(files, o)?;
    report.print(o.json);
    Ok(report.success)
}

/// Runs every trial, scores them and draws the pictures.
pub fn evaluate(files: &MissionFiles, o: &SimOptions) -> Result<XviewReport, MissionError> {
    let mission = &files.mission;
    let m = mission.xview.clone().ok_or_else(|| {
        MissionError::Usage(format!(
            "{}: key `xview`: an xview mission needs an [xview] section",
            files.mission_path.display()
        ))
    })?;
    let xv = XView::new(run::estimator_config(&m)?)
        .map_err(|e| MissionError::Usage(format!("[xview.estimator]: {e}")))?;
    let out = crate::paths::out_dir(o.out.as_deref(), &mission.name)?;
    let wall = Instant::now();
    let mut client = match m.planner {
        XviewPlanner::InProcess => None,
        XviewPlanner::Process => Some(process::XviewClient::start(files)?),
    };
    let mut runs = Vec::new();
    let mut first = None;
    for i in 0..m.trials {
        if crate::signals::stop_requested() {
            log::warn!("stopped after {i} trials");
            break;
        }
        let seed = mission.seed.wrapping_add(u64::from(i));
        let mut localizer = match client.as_mut() {
            Some(c) => run::Localizer::Process(c),
            None => run::Localizer::InProcess,
        };
        let (figures, trace) = run::run_trial(&m, &xv, &mut localizer, seed)?;
        log::info!(
            "trial {i} (seed {seed}): db {} vertices, query {} vertices: error {} m, \
             consistency {} m{}",
            figures.database_vertices,
            figures.query_vertices,
            figures.error_m.map_or("-".into(), |e| format!("{e:.1}")),
            figures
                .consistency_m
                .map_or("-".into(), |c| format!("{c:.2}")),
            figures
                .declined
                .as_ref()
                .map_or(String::new(), |d| format!(" (declined: {d})"))
        );
        if first.is_none() {
            first = Some((seed, trace));
        }
        runs.push(figures);
    }
    drop(client);
    let mut written = Vec::new();
    let report = XviewReport::of(
        &mission.name,
        &m,
        runs,
        Vec::new(),
        wall.elapsed().as_secs_f64(),
    );
    written.push(pictures::pr_curve(&mission.name, &report.pr_curve, &out)?);
    if let Some((seed, trace)) = &first {
        written.push(pictures::top_view(&mission.name, *seed, trace, &out)?);
    }
    Ok(XviewReport {
        pictures: written,
        ..report
    })
}
