//! `onboard sim MISSION` for an `arm_touch` mission: the arm approaches a surface and holds a
//! normal force (§1.3.2, annex D §V-A, annex E §III-D) — the six joints and the Optoforce on a
//! simulated CAN bus, the real drivers, the arm graph in the one loop, in lock-step.
//!
//! With `[arm_touch.evaluation]` the mission runs `runs` times, seeds `seed`, `seed + 1`, ...,
//! each on a surface drawn from its seed (stiffness, tilt, offset); without it once, on the
//! mission's surface. Each run is one record section (`--record`).

pub mod faults;
pub mod report;
pub mod run;
pub mod setup;

use std::time::Instant;

use report::{ArmTouchReport, Distribution};

use super::ugv::MissionFiles;
use crate::error::MissionError;
use crate::run_sim::SimOptions;

/// Runs the mission and prints its figures; true when it succeeded.
pub fn run(files: &MissionFiles, o: &SimOptions) -> Result<bool, MissionError> {
    let report = evaluate(files, o)?;
    report.print(o.json);
    Ok(report.success)
}

/// Runs every run of the mission and scores them.
pub fn evaluate(files: &MissionFiles, o: &SimOptions) -> Result<ArmTouchReport, MissionError> {
    let mission = &files.mission;
    let m = mission.arm_touch.ok_or_else(|| {
        MissionError::Usage(format!(
            "{}: key `arm_touch`: an arm_touch mission needs an [arm_touch] section",
            files.mission_path.display()
        ))
    })?;
    let wall = Instant::now();
    let mut record = crate::recording::create(o.record.as_deref(), mission)?;
    let n = m.evaluation.map_or(1, |e| e.runs);
    let mut runs = Vec::new();
    let mut first_stats = None;
    for i in 0..n {
        let seed = mission.seed.wrapping_add(u64::from(i));
        let sim = setup::run_surface(&m, seed, m.evaluation.is_some());
        let r = run::run_once(files, &m, &sim, seed, record.as_mut(), &format!("run{i}"))?;
        log::info!(
            "run {i} (seed {seed}, K {:.0} N/m): settling {:?} s, force error max {:.3} N",
            sim.stiffness_npm,
            r.figures.settling_time_s,
            r.figures.force_error_max_n
        );
        first_stats.get_or_insert(r.stats);
        let stop = r.figures.interrupted;
        runs.push(r.figures);
        if stop {
            break;
        }
    }
    let record_info = record.map(|r| r.finish()).transpose()?;
    let distribution = Distribution::of(&m, &runs);
    let alloc = runs
        .iter()
        .map(|r| r.alloc_per_cycle_max)
        .max()
        .unwrap_or(0);
    let faults_ok = runs.iter().all(|r| {
        r.faults
            .iter()
            .all(|f| f.cycles_to_safe.is_some_and(|c| c <= 2))
    });
    Ok(ArmTouchReport {
        success: runs
            .iter()
            .all(|r| r.contact && r.holding && !r.interrupted)
            && alloc == 0
            && faults_ok,
        targets_met: runs.iter().all(|r| r.targets_met),
        mission: mission.name.clone(),
        mode: "sim",
        targets: m.targets,
        force_n: m.force_n,
        distribution,
        runs,
        alloc_per_cycle_max: alloc,
        wall_time_s: wall.elapsed().as_secs_f64(),
        record: record_info,
        stats: first_stats,
    })
}
