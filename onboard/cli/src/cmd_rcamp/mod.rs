//! `onboard sim` for the `rcamp` task set: a communication-aware mission (annex B), run twice on
//! the same world and seed — once with the radio planner (WMG + RCAMP, replanning and
//! self-repair) and once with the shortest-path baseline — in lock-step.
//!
//! A run has two phases. The survey (the operator's "brief exploration step" of annex B §V,
//! `rcamp.survey`) drives teleoperation-style shortest paths through waypoints, identical for
//! both planners; with `rcamp.survey_ends_on_link_loss` teleoperation ends when the link is lost. Then the autonomous phase
//! takes the mission's goals. The figures compared (`connected_fraction`, `min_rss_dbm`,
//! `path_length_m`, reconnection) are those of the autonomous phase, which is the planners'
//! doing; the survey's are reported beside them.

mod metrics;
mod pictures;
mod run;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use planners::radio_service::RadioPlannerKind;
use serde::Serialize;

pub use metrics::RunFigures;

use crate::error::CliError;
use crate::signals;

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
    pub baseline: RunFigures,
    /// PNG pictures written.
    pub pictures: Vec<String>,
    /// Wall time of both runs, s.
    pub wall_time_s: f64,
}

/// Whether the mission at `path` is an RCAMP mission (its task sets include `rcamp`).
pub fn is_rcamp(path: &Path) -> Result<bool, CliError> {
    let (mission, _) = settings::load_mission(path)?;
    Ok(mission.tasks.contains(&settings::mission::TaskName::Rcamp))
}

/// Runs the mission (both planners); exit 0 when RCAMP succeeded.
pub fn run(mission_path: &Path, json: bool, out_dir: Option<&Path>) -> Result<ExitCode, CliError> {
    signals::install();
    let (mission, _) = settings::load_mission(mission_path)?;
    let out = out_dir
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("runs").join(&mission.name));
    std::fs::create_dir_all(&out)
        .map_err(|e| CliError::Runtime(format!("{}: cannot create: {e}", out.display())))?;
    let wall = Instant::now();
    let (rcamp, rcamp_trace) = run::run_once(mission_path, RadioPlannerKind::Rcamp, &out)?;
    let (baseline, base_trace) = run::run_once(mission_path, RadioPlannerKind::ShortestPath, &out)?;
    let pictures = pictures::draw(&mission, &out, &rcamp_trace, &base_trace)?;
    let report = RcampReport {
        success: rcamp.reached_goal && rcamp.collisions == 0 && rcamp.alloc_per_cycle_max == 0,
        mission: mission.name.clone(),
        seed: mission.seed,
        rcamp,
        baseline,
        pictures,
        wall_time_s: wall.elapsed().as_secs_f64(),
    };
    print(&report, json);
    Ok(crate::error::outcome(report.success))
}

fn print(r: &RcampReport, json: bool) {
    for (name, f) in [("rcamp", &r.rcamp), ("baseline", &r.baseline)] {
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
