//! `onboard rcamp bench`: RCAMP against the shortest-path baseline and an oracle on random sites
//! (issue 10). Each layout ([`super::layouts`]) is written as a mission file and run three times
//! on the same world and seed: the baseline, RCAMP on the map it learns, and RCAMP on the
//! simulator's true mean field (the oracle, the bound of what planning can do on that channel).
//! The figures are those of the autonomous phase, after the same exploration loop for all three.

use std::path::{Path, PathBuf};
use std::time::Instant;

use ::pictures::{Series, SeriesPicture};
use serde::Serialize;

use super::layouts::Layout;
use super::run::run_once;
use super::{Planner, RunFigures};
use crate::error::MissionError;
use crate::kinds::ugv::MissionFiles;

/// Oracle over baseline by more than this: a layout where planning can matter (issue 10).
const ORACLE_MARGIN: f64 = 0.05;
/// RCAMP this far below the baseline counts as a loss.
const LOSS_MARGIN: f64 = 0.05;

/// What the benchmark is asked for.
#[derive(Debug, Clone)]
pub struct BenchOptions {
    /// How many layouts.
    pub layouts: usize,
    /// Layout `i` is drawn from seed `seed + i`.
    pub seed: u64,
    /// The robot file the missions name.
    pub robot: PathBuf,
    /// Folder for the layouts' missions, logs and the picture.
    pub out: PathBuf,
    /// Print one JSON object as the last line of stdout.
    pub json: bool,
    /// The radio map's mean function in the layouts' missions (`rcamp.map_mean`).
    pub map_mean: settings::rcamp::MapMean,
}

/// One planner's figures on one layout.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct RunSummary {
    /// Connected fraction of the autonomous phase.
    pub connected_fraction: f64,
    /// Time disconnected in the autonomous phase, s.
    pub disconnected_s: f64,
    /// Link losses in the autonomous phase.
    pub link_losses: u32,
    /// Path driven in the autonomous phase, m.
    pub path_length_m: f64,
    /// The goal was reached.
    pub reached_goal: bool,
    /// Collisions.
    pub collisions: u64,
}

impl From<&RunFigures> for RunSummary {
    fn from(f: &RunFigures) -> Self {
        Self {
            connected_fraction: f.connected_fraction,
            disconnected_s: f.disconnected_s,
            link_losses: f.link_losses,
            path_length_m: f.path_length_m,
            reached_goal: f.reached_goal,
            collisions: f.collisions,
        }
    }
}

/// One layout's three runs.
#[derive(Debug, Clone, Serialize)]
pub struct LayoutResult {
    /// Its index.
    pub index: usize,
    /// Its seed.
    pub seed: u64,
    /// Its mission file.
    pub mission: String,
    /// Straight-line distance from start to goal, m.
    pub span_m: f64,
    /// Buildings.
    pub buildings: usize,
    /// APs.
    pub aps: usize,
    /// Shortest-path baseline.
    pub baseline: RunSummary,
    /// RCAMP on the learned map.
    pub rcamp: RunSummary,
    /// RCAMP on the true mean field.
    pub oracle: RunSummary,
    /// (RCAMP − baseline) / (oracle − baseline), where the oracle gains more than 0.05.
    pub gap_closed: Option<f64>,
}

/// Means over the layouts.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Means {
    /// Connected fraction.
    pub connected_fraction: f64,
    /// Time disconnected, s.
    pub disconnected_s: f64,
    /// Link losses.
    pub link_losses: f64,
    /// Path length, m.
    pub path_length_m: f64,
    /// Share of layouts with the goal reached.
    pub reached_goal: f64,
}

impl Means {
    fn of(runs: &[RunSummary]) -> Self {
        let n = runs.len().max(1) as f64;
        let mean = |f: fn(&RunSummary) -> f64| runs.iter().map(f).sum::<f64>() / n;
        Self {
            connected_fraction: mean(|r| r.connected_fraction),
            disconnected_s: mean(|r| r.disconnected_s),
            link_losses: mean(|r| f64::from(r.link_losses)),
            path_length_m: mean(|r| r.path_length_m),
            reached_goal: mean(|r| f64::from(u8::from(r.reached_goal))),
        }
    }
}

/// The targets beside what was measured (reported, never used to change a run).
#[derive(Debug, Clone, Serialize)]
pub struct Targets {
    /// Layouts run (target: 40 or more).
    pub layouts: usize,
    /// Layouts where the oracle beats the baseline by more than 0.05.
    pub layouts_that_matter: usize,
    /// Σ(RCAMP − baseline) / Σ(oracle − baseline) over those (target ≥ 0.6).
    pub gap_closed: Option<f64>,
    /// Median of the per-layout gap closed over those.
    pub gap_closed_median: Option<f64>,
    /// Share of all layouts with RCAMP more than 0.05 below the baseline (target ≤ 0.10).
    pub rcamp_loses_fraction: f64,
    /// Mean RCAMP path over mean baseline path (target ≤ 1.5).
    pub path_ratio: f64,
    /// Every target met.
    pub met: bool,
}

/// The benchmark's report.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// First seed.
    pub seed: u64,
    /// The radio map's mean function RCAMP used.
    pub map_mean: settings::rcamp::MapMean,
    /// Per layout.
    pub layouts: Vec<LayoutResult>,
    /// Means of the baseline.
    pub baseline: Means,
    /// Means of RCAMP.
    pub rcamp: Means,
    /// Means of the oracle.
    pub oracle: Means,
    /// Against the targets.
    pub targets: Targets,
    /// The distribution picture.
    pub picture: Option<String>,
    /// Stopped by a signal before all layouts ran.
    pub interrupted: bool,
    /// Wall time, s.
    pub wall_time_s: f64,
}

/// Runs the benchmark and prints its report; true when every run completed without collision.
pub fn run(o: &BenchOptions) -> Result<bool, MissionError> {
    if o.layouts == 0 {
        return Err(MissionError::Usage("--layouts must be at least 1".into()));
    }
    let robot = std::fs::canonicalize(&o.robot)
        .map_err(|e| MissionError::Usage(format!("{}: {e}", o.robot.display())))?;
    let dir = o.out.join("layouts");
    std::fs::create_dir_all(&dir)
        .map_err(|e| MissionError::Usage(format!("{}: cannot create: {e}", dir.display())))?;
    // One line per layout is the benchmark's progress; the runs' own info lines would bury it.
    if std::env::var_os("RUST_LOG").is_none() {
        log::set_max_level(log::LevelFilter::Warn);
    }
    let wall = Instant::now();
    let mut results = Vec::with_capacity(o.layouts);
    let mut interrupted = false;
    for index in 0..o.layouts {
        if crate::signals::stop_requested() {
            interrupted = true;
            break;
        }
        let seed = o.seed.wrapping_add(index as u64);
        match run_layout(index, seed, &robot, &dir, o.map_mean)? {
            Some(r) => {
                eprintln!(
                    "layout {index:3} (seed {seed}): connected baseline {:.2}, RCAMP {:.2}, oracle {:.2}; path {:.0} / {:.0} / {:.0} m",
                    r.baseline.connected_fraction,
                    r.rcamp.connected_fraction,
                    r.oracle.connected_fraction,
                    r.baseline.path_length_m,
                    r.rcamp.path_length_m,
                    r.oracle.path_length_m
                );
                results.push(r);
            }
            None => {
                interrupted = true;
                break;
            }
        }
    }
    if results.is_empty() {
        return Err(MissionError::Runtime(
            "interrupted before the first layout".into(),
        ));
    }
    let picture = draw(&results, &o.out)?;
    let mut report = summarise(o.seed, results, picture, interrupted, wall);
    report.map_mean = o.map_mean;
    print(&report, o.json);
    let clean = report
        .layouts
        .iter()
        .all(|l| l.baseline.collisions + l.rcamp.collisions + l.oracle.collisions == 0);
    Ok(clean && !interrupted)
}

/// The three runs of one layout; None when a stop was asked for during them.
fn run_layout(
    index: usize,
    seed: u64,
    robot: &Path,
    dir: &Path,
    map_mean: settings::rcamp::MapMean,
) -> Result<Option<LayoutResult>, MissionError> {
    let layout = Layout::random(seed);
    let name = format!("layout_{index:03}");
    let path = dir.join(format!("{name}.toml"));
    let mean = match map_mean {
        settings::rcamp::MapMean::PathLoss => "path_loss",
        settings::rcamp::MapMean::Constant => "constant",
    };
    std::fs::write(&path, layout.mission_toml(&name, robot, mean))
        .map_err(|e| MissionError::Usage(format!("{}: cannot write: {e}", path.display())))?;
    let files = MissionFiles::load(&path)?;
    let out = dir.join(&name);
    let mut runs = Vec::with_capacity(3);
    for planner in [Planner::Shortest, Planner::Rcamp, Planner::Oracle] {
        let r = run_once(&files, planner, &out, None)?;
        if r.interrupted {
            return Ok(None);
        }
        runs.push(RunSummary::from(&r.figures));
    }
    let (baseline, rcamp, oracle) = (runs[0], runs[1], runs[2]);
    let gain = oracle.connected_fraction - baseline.connected_fraction;
    Ok(Some(LayoutResult {
        index,
        seed,
        mission: path.display().to_string(),
        span_m: layout.span_m(),
        buildings: layout.buildings.len(),
        aps: layout.aps.len(),
        baseline,
        rcamp,
        oracle,
        gap_closed: (gain > ORACLE_MARGIN)
            .then(|| (rcamp.connected_fraction - baseline.connected_fraction) / gain),
    }))
}

fn summarise(
    seed: u64,
    layouts: Vec<LayoutResult>,
    picture: Option<String>,
    interrupted: bool,
    wall: Instant,
) -> BenchReport {
    let pick = |f: fn(&LayoutResult) -> RunSummary| layouts.iter().map(f).collect::<Vec<_>>();
    let (baseline, rcamp, oracle) = (
        Means::of(&pick(|l| l.baseline)),
        Means::of(&pick(|l| l.rcamp)),
        Means::of(&pick(|l| l.oracle)),
    );
    let matter: Vec<&LayoutResult> = layouts.iter().filter(|l| l.gap_closed.is_some()).collect();
    let sum = |f: fn(&LayoutResult) -> f64| matter.iter().map(|l| f(l)).sum::<f64>();
    let gap_closed = (!matter.is_empty()).then(|| {
        sum(|l| l.rcamp.connected_fraction - l.baseline.connected_fraction)
            / sum(|l| l.oracle.connected_fraction - l.baseline.connected_fraction)
    });
    let mut gaps: Vec<f64> = matter.iter().filter_map(|l| l.gap_closed).collect();
    gaps.sort_by(f64::total_cmp);
    let gap_closed_median = (!gaps.is_empty()).then(|| gaps[gaps.len() / 2]);
    let losses = layouts
        .iter()
        .filter(|l| l.rcamp.connected_fraction < l.baseline.connected_fraction - LOSS_MARGIN)
        .count();
    let rcamp_loses_fraction = losses as f64 / layouts.len() as f64;
    let path_ratio = rcamp.path_length_m / baseline.path_length_m.max(1e-9);
    let met = layouts.len() >= 40
        && gap_closed.is_some_and(|g| g >= 0.6)
        && rcamp_loses_fraction <= 0.10
        && path_ratio <= 1.5;
    BenchReport {
        seed,
        map_mean: settings::rcamp::MapMean::default(),
        targets: Targets {
            layouts: layouts.len(),
            layouts_that_matter: matter.len(),
            gap_closed,
            gap_closed_median,
            rcamp_loses_fraction,
            path_ratio,
            met,
        },
        layouts,
        baseline,
        rcamp,
        oracle,
        picture,
        interrupted,
        wall_time_s: wall.elapsed().as_secs_f64(),
    }
}

/// The connected fraction of every layout, sorted, one curve per planner.
fn draw(results: &[LayoutResult], out: &Path) -> Result<Option<String>, MissionError> {
    let curve = |name: &str, f: fn(&LayoutResult) -> f64| {
        let mut v: Vec<f64> = results.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        Series {
            name: name.into(),
            points: v
                .into_iter()
                .enumerate()
                .map(|(i, c)| ((i + 1) as f64, 100.0 * c))
                .collect(),
        }
    };
    let mut picture = SeriesPicture::new(
        format!(
            "RCAMP layout benchmark: connected fraction over {} layouts, sorted",
            results.len()
        ),
        vec![
            curve("baseline", |l| l.baseline.connected_fraction),
            curve("RCAMP", |l| l.rcamp.connected_fraction),
            curve("oracle", |l| l.oracle.connected_fraction),
        ],
        None,
    );
    picture.axes = ("layouts, sorted".into(), "connected (%)".into());
    let path = out.join("layouts.png");
    ::pictures::write(&path, &picture).map_err(|e| MissionError::Runtime(e.to_string()))?;
    Ok(Some(path.display().to_string()))
}

fn print(r: &BenchReport, json: bool) {
    eprintln!(
        "{:>9} {:>10} {:>14} {:>12} {:>8} {:>7}",
        "planner", "connected", "disconnected s", "link losses", "path m", "goal"
    );
    for (name, m) in [
        ("baseline", &r.baseline),
        ("RCAMP", &r.rcamp),
        ("oracle", &r.oracle),
    ] {
        eprintln!(
            "{name:>9} {:>10.3} {:>14.1} {:>12.2} {:>8.1} {:>7.2}",
            m.connected_fraction, m.disconnected_s, m.link_losses, m.path_length_m, m.reached_goal
        );
    }
    let t = &r.targets;
    eprintln!(
        "{} layouts, {} where the oracle gains > {ORACLE_MARGIN}: gap closed {} (target >= 0.6; median {}), \
RCAMP loses on {:.1} % (target <= 10 %), path ratio {:.2} (target <= 1.5): {}",
        t.layouts,
        t.layouts_that_matter,
        t.gap_closed.map_or("-".into(), |g| format!("{g:.2}")),
        t.gap_closed_median
            .map_or("-".into(), |g| format!("{g:.2}")),
        100.0 * t.rcamp_loses_fraction,
        t.path_ratio,
        if t.met {
            "targets met"
        } else {
            "targets MISSED"
        }
    );
    if let Some(p) = &r.picture {
        eprintln!("picture written to {p}");
    }
    if json {
        match serde_json::to_string(r) {
            Ok(s) => println!("{s}"),
            Err(e) => eprintln!("error: cannot encode the report: {e}"),
        }
    }
}
