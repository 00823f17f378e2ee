//! `onboard sim MISSION` for a `mav_pick` mission: aerial picking and delivery with the EPM
//! gripper (the picking paper's table IV), trial after trial — the real MAVLink 2 driver on a
//! stepped simulated autopilot, the real EPM driver on the simulated pulse-driver board, the
//! down camera and its detector, the pick task's fig. 4 state machine, all in the one loop in
//! lock-step. Trial i runs seed `seed + i`; with `compare_without_tracking` every seed runs
//! again without the tracker. Each trial is one record section (`--record`).

pub mod report;
pub mod run;
pub mod setup;

use std::time::Instant;

use report::{MavPickReport, TrialSet};

use super::ugv::MissionFiles;
use crate::error::MissionError;
use crate::run_sim::SimOptions;

/// Runs the mission and prints its figures; true when it succeeded.
pub fn run(files: &MissionFiles, o: &SimOptions) -> Result<bool, MissionError> {
    let report = evaluate(files, o)?;
    report.print(o.json);
    Ok(report.success)
}

/// Runs every trial and scores them.
pub fn evaluate(files: &MissionFiles, o: &SimOptions) -> Result<MavPickReport, MissionError> {
    let mission = &files.mission;
    let m = mission.mav_pick.clone().ok_or_else(|| {
        MissionError::Usage(format!(
            "{}: key `mav_pick`: a mav_pick mission needs a [mav_pick] section",
            files.mission_path.display()
        ))
    })?;
    let wall = Instant::now();
    let mut record = crate::recording::create(o.record.as_deref(), mission)?;
    let mut first_stats = None;
    let mut sets = Vec::new();
    let configs: &[bool] = if m.compare_without_tracking {
        &[true, false]
    } else {
        &[true]
    };
    for &tracking in configs {
        let robot = run::with_tracking(&files.robot, tracking);
        let mut runs = Vec::new();
        for i in 0..m.trials {
            let seed = mission.seed.wrapping_add(u64::from(i));
            let name = format!("{}trial{i}", if tracking { "" } else { "untracked_" });
            let r = run::run_trial(files, &robot, &m, seed, record.as_mut(), &name)?;
            log::info!(
                "trial {i} (seed {seed}, {} {}, tracking {tracking}): {} after {} tries",
                r.figures.draw.colour,
                r.figures.draw.shape,
                if r.figures.success {
                    "delivered"
                } else {
                    "failed"
                },
                r.figures.pick_attempts
            );
            first_stats.get_or_insert(r.stats);
            let stop = r.figures.interrupted;
            runs.push(r.figures);
            if stop {
                break;
            }
        }
        sets.push(TrialSet::of(tracking, runs));
    }
    let record_info = record.map(|r| r.finish()).transpose()?;
    let alloc = sets
        .iter()
        .flat_map(|s| s.runs.iter().map(|r| r.alloc_per_cycle_max))
        .max()
        .unwrap_or(0);
    let mut sets = sets.into_iter();
    let tracked = sets
        .next()
        .ok_or_else(|| MissionError::Runtime("no trial ran".into()))?;
    let without_tracking = sets.next();
    Ok(MavPickReport {
        mission: mission.name.clone(),
        success: tracked.successes == tracked.trials && alloc == 0,
        tracked,
        without_tracking,
        alloc_per_cycle_max: alloc,
        wall_time_s: wall.elapsed().as_secs_f64(),
        record: record_info,
        stats: first_stats,
    })
}
