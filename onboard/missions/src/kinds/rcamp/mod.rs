//! `onboard sim` for a mission of kind `rcamp`: a communication-aware mission (annex B), run twice on
//! the same world and seed — once with the radio planner (WMG + RCAMP, replanning and
//! self-repair) and once with the shortest-path baseline — in lock-step.
//!
//! A run has two phases. The survey (the operator's "brief exploration step" of annex B §V,
//! `rcamp.survey`) drives teleoperation-style shortest paths through waypoints, identical for
//! both planners; with `rcamp.survey_ends_on_link_loss` teleoperation ends when the link is lost. Then the autonomous phase
//! takes the mission's goals. The figures compared (`connected_fraction`, `min_rss_dbm`,
//! `path_length_m`, reconnection) are those of the autonomous phase, which is the planners'
//! doing; the survey's are reported beside them.

pub mod bench;
mod layouts;
mod metrics;
mod oracle;
mod pictures;
mod run;

use std::time::Instant;

use serde::Serialize;

pub use metrics::RunFigures;

use crate::error::MissionError;
use crate::kinds::ugv::MissionFiles;
use crate::run_sim::{PictureTarget, SimOptions};

/// Who plans the autonomous phase of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Planner {
    /// WMG + RCAMP on the learned map, replanning and self-repair.
    Rcamp,
    /// The shortest-path baseline.
    Shortest,
    /// RCAMP on the simulator's true mean RSS field: the upper bound of the layout benchmark.
    Oracle,
}

/// The whole mission's report.
#[derive(Debug, Clone, Serialize)]
pub struct RcampReport {
    /// RCAMP reached the goal without collisions and without allocating in the loop.
    pub success: bool,
    /// Mission name.
    pub mission: String,
    /// Seed.
    pub seed: u64,
    /// The communication-aware run.
    pub rcamp: RunFigures,
    /// The shortest-path baseline.
    pub baseline: Option<RunFigures>,
    /// PNG pictures written.
    pub pictures: Vec<String>,
    /// Wall time of both runs, s.
    pub wall_time_s: f64,
    /// A stop was asked for (SIGINT, SIGTERM): what was observed until then.
    pub interrupted: bool,
    /// The record, when one was written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record: Option<crate::report::RecordInfo>,
}

/// Runs the mission (both planners) and prints its report; true when RCAMP succeeded.
pub fn run(
    files: &MissionFiles,
    o: &SimOptions,
    picture: Option<&PictureTarget>,
) -> Result<bool, MissionError> {
    let mission = &files.mission;
    let out = crate::paths::out_dir(o.out.as_deref(), &mission.name)?;
    let mut record = crate::recording::create(o.record.as_deref(), mission)?;
    let wall = Instant::now();
    let rcamp = run::run_once(files, Planner::Rcamp, &out, record.as_mut())?;
    let baseline = if rcamp.interrupted {
        None
    } else {
        Some(run::run_once(
            files,
            Planner::Shortest,
            &out,
            record.as_mut(),
        )?)
    };
    let interrupted = rcamp.interrupted || baseline.as_ref().is_some_and(|b| b.interrupted);
    let pictures = match &baseline {
        Some(b) if !interrupted => pictures::draw(mission, &out, &rcamp.trace, &b.trace)?,
        _ => Vec::new(),
    };
    if let Some(p) = picture {
        let trace = ::pictures::MissionTrace {
            driven: rcamp.trace.driven.iter().map(|q| (q[0], q[1])).collect(),
            ..::pictures::MissionTrace::default()
        };
        p.write(&::pictures::mission_picture(
            mission,
            files.robot.geometry.radius_m,
            &trace,
        ))?;
    }
    let f = &rcamp.figures;
    let report = RcampReport {
        success: f.reached_goal && f.collisions == 0 && f.alloc_per_cycle_max == 0 && !interrupted,
        mission: mission.name.clone(),
        seed: mission.seed,
        rcamp: rcamp.figures,
        baseline: baseline.map(|b| b.figures),
        pictures,
        wall_time_s: wall.elapsed().as_secs_f64(),
        interrupted,
        record: record.map(|r| r.finish()).transpose()?,
    };
    print(&report, o.json);
    Ok(report.success)
}

fn print(r: &RcampReport, json: bool) {
    for (name, f) in [("rcamp", Some(&r.rcamp)), ("baseline", r.baseline.as_ref())] {
        let Some(f) = f else {
            eprintln!("{name:>8}: not run (interrupted)");
            continue;
        };
        eprintln!(
            "{name:>8}: goal {}, connected {:.1} %, min RSS {}, path {:.1} m, {:.1} s{}",
            if f.reached_goal {
                "reached"
            } else {
                "NOT reached"
            },
            100.0 * f.connected_fraction,
            f.min_rss_dbm.map_or("-".into(), |v| format!("{v:.0} dBm")),
            f.path_length_m,
            f.time_s,
            match (f.reconnect_time_s, f.reconnect_distance_m) {
                (Some(t), Some(d)) => format!(", reconnected after {t:.1} s and {d:.1} m"),
                _ if f.link_losses > 0 => ", never reconnected".into(),
                _ => String::new(),
            }
        );
    }
    for p in &r.pictures {
        eprintln!("picture written to {p}");
    }
    if json {
        match serde_json::to_string(r) {
            Ok(s) => println!("{s}"),
            Err(e) => eprintln!("error: cannot encode the report: {e}"),
        }
    }
}
