//! The DoA evaluation matrix (`[doa_matrix]` of a `doa_evaluation` mission, issue 10 part 5):
//! every cell (AP power x adapter gain error x path) runs the mission three times with the
//! controller in the loop (ours, the reference, ours with the front-left adapter failed) on the
//! same world, path and seed, and scores the oracle (the simulator's noise-free local-mean
//! gradient) on the same samples as the bound. One JSON line on stdout, a table on stderr.
//!
//! The cells and paths come from the mission file; nothing here adapts to the figures. The gain
//! errors a cell draws are ground truth, reported beside the figures and never given to the
//! controller.

use serde::Serialize;
use settings::doa_matrix::{DoaMatrix, DoaPath};
use settings::mission::MissionConfig;
use sim_radio::SimWifi;
use sim_radio::eval::metrics::Figures;

use super::doa_eval::{
    DoaFigures, TARGET_ERROR_REDUCTION, TARGET_FAILED_RATIO, TARGET_TRUE, VARIANTS, run_once,
    targets, variant_configs,
};
use super::ugv::MissionFiles;
use crate::error::MissionError;

/// One estimator's figures in a cell, as reported.
#[derive(Debug, Clone, Serialize)]
pub struct RunFigures {
    /// The figures (see `sim_radio::eval::metrics::Figures`).
    #[serde(flatten)]
    pub figures: Figures,
    /// The run reached every goal without collision.
    pub success: bool,
    /// Most allocations in one cycle of the run.
    pub alloc_per_cycle_max: u64,
}

impl RunFigures {
    fn of(f: &DoaFigures) -> Self {
        Self {
            figures: f.figures,
            success: f.success,
            alloc_per_cycle_max: f.alloc_per_cycle_max,
        }
    }
}

/// One cell of the matrix.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    /// The AP's RSS at 1 m, dBm.
    pub ap_rss_d0_dbm: f64,
    /// The gain-error bound, dB.
    pub gain_error_db: f64,
    /// The gain errors the simulator drew for this cell, per adapter in reading order, dB
    /// (ground truth: the controller is not told).
    pub gain_errors_drawn_db: Vec<f64>,
    /// The path's name.
    pub path: String,
    /// Share of scored samples in line of sight of the AP.
    pub line_of_sight_fraction: f64,
    /// Mean distance from the AP over the scored samples, m.
    pub mean_distance_m: f64,
    /// Ours (world fit, five adapters).
    pub ours: RunFigures,
    /// The reference (finite differences, annex C eqs. 2-3).
    pub reference: RunFigures,
    /// The oracle on the samples of ours' run (error 0 by definition).
    pub oracle: Figures,
    /// Ours with the front-left adapter failed from the start.
    pub ours_one_adapter_failed: RunFigures,
    /// 1 - ours / reference of the mean DoA error.
    pub error_reduction: f64,
    /// Ours with the failed adapter over ours with all five, mean DoA error.
    pub failed_error_ratio: f64,
    /// Whether the cell met each target: error reduction, `_true` figures, failed ratio.
    pub met: [bool; 3],
}

#[derive(Serialize)]
struct TargetSpec {
    error_reduction_at_least: f64,
    true_figures_at_least: [f64; 4],
    failed_error_ratio_at_most: f64,
}

#[derive(Serialize)]
struct MatrixReport<'a> {
    mission: &'a str,
    seed: u64,
    success: bool,
    targets: TargetSpec,
    cells: &'a [Cell],
    cells_total: usize,
    cells_meeting_error_reduction: usize,
    cells_meeting_true_figures: usize,
    cells_meeting_failed_ratio: usize,
    alloc_per_cycle_max: u64,
}

/// The mission of one cell: the path, and the AP power and gain error of the cell.
fn cell_mission(base: &MissionConfig, p0: f64, gain_error: f64, path: &DoaPath) -> MissionConfig {
    let mut m = base.clone();
    m.doa_matrix = None;
    m.start = path.start;
    m.goals = path.goals.clone();
    m.duration_s = path.duration_s;
    if let Some(r) = m.radio.as_mut() {
        for ap in &mut r.aps {
            ap.rss_d0_dbm = p0;
        }
        r.wifi.gain_error_db = gain_error;
    }
    m
}

/// Runs every cell and prints the report; true when every run reached its goals.
pub fn run(files: &MissionFiles, matrix: &DoaMatrix, json: bool) -> Result<bool, MissionError> {
    let mut cells = Vec::new();
    let total = matrix.ap_rss_d0_dbm.len() * matrix.gain_error_db.len() * matrix.paths.len();
    for &p0 in &matrix.ap_rss_d0_dbm {
        for &gain_error in &matrix.gain_error_db {
            for path in &matrix.paths {
                let mission = cell_mission(&files.mission, p0, gain_error, path);
                log::info!(
                    "doa matrix cell {} of {total}: AP {p0} dBm, gain error {gain_error} dB, path {}",
                    cells.len() + 1,
                    path.name
                );
                let drawn = SimWifi::from_mission(&mission, &files.robot)
                    .map_err(|e| MissionError::Usage(e.to_string()))?
                    .map_or(Vec::new(), |w| w.gain_errors_db().to_vec());
                let mut figures = Vec::with_capacity(3);
                for v in &VARIANTS {
                    let (m, r) = variant_configs(files, &mission, v)?;
                    let name = format!("{}_{}", v.run, cells.len());
                    let (run, f) = run_once(files, &m, &r, None, v, &name)?;
                    if run.report.interrupted {
                        return Err(MissionError::Runtime("the matrix was interrupted".into()));
                    }
                    figures.push(f);
                }
                let [ours, reference, failed] = <[DoaFigures; 3]>::try_from(figures)
                    .map_err(|_| MissionError::Runtime("a run is missing".into()))?;
                let t = targets(&ours.figures, &reference.figures, &failed.figures);
                let cell = Cell {
                    ap_rss_d0_dbm: p0,
                    gain_error_db: gain_error,
                    gain_errors_drawn_db: drawn,
                    path: path.name.clone(),
                    line_of_sight_fraction: ours.line_of_sight_fraction,
                    mean_distance_m: ours.mean_distance_m,
                    oracle: ours.oracle,
                    ours: RunFigures::of(&ours),
                    reference: RunFigures::of(&reference),
                    ours_one_adapter_failed: RunFigures::of(&failed),
                    error_reduction: t.error_reduction_vs_reference,
                    failed_error_ratio: t.failed_error_ratio,
                    met: [
                        t.error_reduction_met,
                        t.ours_true_met,
                        t.failed_error_ratio_met,
                    ],
                };
                eprintln!("{}", row(&cell));
                cells.push(cell);
            }
        }
    }
    let success = cells
        .iter()
        .all(|c| c.ours.success && c.reference.success && c.ours_one_adapter_failed.success);
    let count = |i: usize| cells.iter().filter(|c| c.met[i]).count();
    eprintln!("\n{}", table(&cells));
    eprintln!(
        "cells meeting: error reduction >= {:.0} %: {}/{}; _true figures >= {:?}: {}/{}; \
         failed ratio <= {}: {}/{}",
        100.0 * TARGET_ERROR_REDUCTION,
        count(0),
        cells.len(),
        TARGET_TRUE,
        count(1),
        cells.len(),
        TARGET_FAILED_RATIO,
        count(2),
        cells.len()
    );
    if json {
        let report = MatrixReport {
            mission: &files.mission.name,
            seed: files.mission.seed,
            success,
            targets: TargetSpec {
                error_reduction_at_least: TARGET_ERROR_REDUCTION,
                true_figures_at_least: TARGET_TRUE,
                failed_error_ratio_at_most: TARGET_FAILED_RATIO,
            },
            cells_total: cells.len(),
            cells_meeting_error_reduction: count(0),
            cells_meeting_true_figures: count(1),
            cells_meeting_failed_ratio: count(2),
            alloc_per_cycle_max: cells
                .iter()
                .flat_map(|c| {
                    [
                        c.ours.alloc_per_cycle_max,
                        c.reference.alloc_per_cycle_max,
                        c.ours_one_adapter_failed.alloc_per_cycle_max,
                    ]
                })
                .max()
                .unwrap_or(0),
            cells: &cells,
        };
        match serde_json::to_string(&report) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                return Err(MissionError::Runtime(format!(
                    "report not serialisable: {e}"
                )));
            }
        }
    }
    Ok(success)
}

fn yes(b: bool) -> &'static str {
    if b { "met" } else { "MISSED" }
}

/// One progress line per cell.
fn row(c: &Cell) -> String {
    format!(
        "cell AP {:+.0} dBm, gain error {:.0} dB, {}: error ours {:.3} ref {:.3} oracle {:.3} rad \
         ({:+.1} %), failed x{:.2}",
        c.ap_rss_d0_dbm,
        c.gain_error_db,
        c.path,
        c.ours.figures.mean_abs_doa_error_rad,
        c.reference.figures.mean_abs_doa_error_rad,
        c.oracle.mean_abs_doa_error_rad,
        -100.0 * c.error_reduction,
        c.failed_error_ratio
    )
}

/// The readable table: one line per cell.
fn table(cells: &[Cell]) -> String {
    let mut out = String::from(
        "AP dBm | gain dB | path          | err ours  ref   orac | reduc. | ours table 1 (sens spec prec acc) | ours _true (sens spec prec acc) | oracle table 1          | failed x | targets (red/true/fail)\n",
    );
    for c in cells {
        let f = &c.ours.figures;
        let o = &c.oracle;
        out.push_str(&format!(
            "{:>6.0} | {:>7.0} | {:<13} | {:>8.3} {:>5.3} {:>5.3} | {:>5.1}% | {:.2} {:.2} {:.2} {:.2}                     | {:.2} {:.2} {:.2} {:.2}                 | {:.2} {:.2} {:.2} {:.2}     | {:>8.2} | {}/{}/{}\n",
            c.ap_rss_d0_dbm,
            c.gain_error_db,
            c.path,
            f.mean_abs_doa_error_rad,
            c.reference.figures.mean_abs_doa_error_rad,
            o.mean_abs_doa_error_rad,
            100.0 * c.error_reduction,
            f.sensitivity,
            f.specificity,
            f.precision,
            f.accuracy,
            f.sensitivity_true,
            f.specificity_true,
            f.precision_true,
            f.accuracy_true,
            o.sensitivity,
            o.specificity,
            o.precision,
            o.accuracy,
            c.failed_error_ratio,
            yes(c.met[0]),
            yes(c.met[1]),
            yes(c.met[2]),
        ));
    }
    out
}
