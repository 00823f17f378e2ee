//! The tactile missions' figures: per case, the labels (annex D) or region counts (annex E)
//! against the truth, the interactions against the reference's, the compute per step, and the
//! touches themselves. Printed as lines for people and one JSON line (`--json`).

use std::path::PathBuf;

use serde::Serialize;
use settings::tactile::{DeformTargets, ExploreMission, ExploreTargets};

use super::probe::{Touch, TouchEnd};
use crate::report::{RecordInfo, print_json_line};

/// One touch as the report shows it.
#[derive(Debug, Clone, Serialize)]
pub struct TouchFigure {
    /// The target, m.
    pub target: [f64; 3],
    /// How it ended: held, no_contact, timed_out, interrupted, unreachable.
    pub end: &'static str,
    /// Samples measured.
    pub samples: usize,
    /// Mission time of the touch, s.
    pub duration_s: f64,
    /// The tip's height at the end (the contact, or the deepest point of a miss), m, from the
    /// measured joints.
    pub end_z_m: Option<f64>,
    /// The tip at the end, m.
    pub end_tip: Option<[f64; 3]>,
}

fn end_name(e: TouchEnd) -> &'static str {
    match e {
        TouchEnd::Held => "held",
        TouchEnd::NoContact => "no_contact",
        TouchEnd::TimedOut => "timed_out",
        TouchEnd::Interrupted => "interrupted",
        TouchEnd::Unreachable => "unreachable",
    }
}

impl TouchFigure {
    /// The figure of `t` at `target`.
    pub fn of(target: [f64; 3], t: &Touch) -> Self {
        Self {
            target,
            end: end_name(t.end),
            samples: t.samples.len(),
            duration_s: t.duration_s,
            end_z_m: t.samples.last().map(|s| s.tip[2]),
            end_tip: t.samples.last().map(|s| s.tip),
        }
    }

    /// Whether the arm touched (or tried to) at all: an interaction.
    pub fn is_interaction(&self) -> bool {
        self.end != "unreachable"
    }
}

/// A region's label against its truth.
#[derive(Debug, Clone, Serialize)]
pub struct RegionResult {
    /// The table's name for it.
    pub name: String,
    /// The query disc: centre x, y and radius, m.
    pub query: [f64; 3],
    /// The truth.
    pub truth: &'static str,
    /// The classifier's label.
    pub label: &'static str,
    /// The model's mean height there, relative to the table, m.
    pub height_m: f64,
}

/// One exploration run.
#[derive(Debug, Clone, Serialize)]
pub struct ExploreRun {
    /// The case.
    pub case: u32,
    /// Its seed.
    pub seed: u64,
    /// Points of the surface cloud.
    pub cloud_points: usize,
    /// The planner's step (random field, Delaunay, ROI, the implicit surface's training), ms.
    pub step_ms: f64,
    /// Its stages: random field, Delaunay, ROI, implicit surface, all, ms.
    pub stage_ms: Vec<f64>,
    /// Each touch's update of the implicit surface, ms.
    pub update_ms: Vec<f64>,
    /// The touches.
    pub touches: Vec<TouchFigure>,
    /// The regions.
    pub regions: Vec<RegionResult>,
    /// Mission time of all touches, s (arm motion).
    pub touch_time_s: f64,
    /// Most allocations in one control cycle of any touch.
    pub alloc_per_cycle_max: u64,
    /// Stopped by a signal.
    pub interrupted: bool,
    /// The iso-surface's PLY, when written.
    pub mesh: Option<PathBuf>,
}

impl ExploreRun {
    /// Every region labelled as its truth.
    pub fn labels_right(&self) -> bool {
        !self.regions.is_empty() && self.regions.iter().all(|r| r.truth == r.label)
    }

    /// Interactions (touches tried).
    pub fn interactions(&self) -> usize {
        self.touches.iter().filter(|t| t.is_interaction()).count()
    }

    /// The step's compute, its updates included, ms.
    pub fn compute_ms(&self) -> f64 {
        self.step_ms + self.update_ms.iter().sum::<f64>()
    }
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One case's figures.
#[derive(Debug, Clone, Serialize)]
pub struct ExploreCase {
    /// The case.
    pub case: u32,
    /// Runs.
    pub runs: usize,
    /// Runs with every label right.
    pub labels_right: usize,
    /// Their fraction.
    pub label_rate: f64,
    /// Interactions per run: mean and max.
    pub interactions_mean: f64,
    /// See `interactions_mean`.
    pub interactions_max: usize,
    /// The reference's interactions for the case.
    pub reference_interactions: u32,
    /// Compute per step (updates included), ms: median and max.
    pub compute_median_ms: f64,
    /// See `compute_median_ms`.
    pub compute_max_ms: f64,
    /// The label rate, interactions and compute within their targets.
    pub targets_met: bool,
    /// The runs.
    pub detail: Vec<ExploreRun>,
}

impl ExploreCase {
    /// Scores `runs` of `case` against `targets` (the reference's `limit` interactions).
    pub fn of(case: u32, limit: u32, runs: Vec<ExploreRun>, targets: &ExploreTargets) -> Self {
        let n = runs.len();
        let right = runs.iter().filter(|r| r.labels_right()).count();
        let inter: Vec<usize> = runs.iter().map(ExploreRun::interactions).collect();
        let mut compute: Vec<f64> = runs.iter().map(ExploreRun::compute_ms).collect();
        let compute_max_ms = compute.iter().copied().fold(0.0, f64::max);
        let label_rate = right as f64 / n.max(1) as f64;
        let interactions_max = inter.iter().copied().max().unwrap_or(0);
        Self {
            case,
            runs: n,
            labels_right: right,
            label_rate,
            interactions_mean: inter.iter().sum::<usize>() as f64 / n.max(1) as f64,
            interactions_max,
            reference_interactions: limit,
            compute_median_ms: median(&mut compute),
            compute_max_ms,
            targets_met: n > 0
                && label_rate >= targets.label_rate
                && interactions_max <= limit as usize
                && compute_max_ms <= targets.step_compute_s * 1e3,
            detail: runs,
        }
    }
}

/// An explore mission's report.
#[derive(Debug, Clone, Serialize)]
pub struct ExploreReport {
    /// Mission name.
    pub mission: String,
    /// Every case met its targets, nothing allocated in a cycle, not interrupted.
    pub success: bool,
    /// The targets.
    pub targets: ExploreTargets,
    /// The cases.
    pub cases: Vec<ExploreCase>,
    /// Most allocations in one control cycle of any touch.
    pub alloc_per_cycle_max: u64,
    /// Stopped by a signal.
    pub interrupted: bool,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// The record, if one was written.
    pub record: Option<RecordInfo>,
    /// Where the clouds and meshes went.
    pub out: Option<PathBuf>,
}

impl ExploreReport {
    /// The report of `cases`.
    pub fn new(
        mission: String,
        m: &ExploreMission,
        cases: Vec<ExploreCase>,
        interrupted: bool,
        wall_time_s: f64,
        record: Option<RecordInfo>,
        out: Option<PathBuf>,
    ) -> Self {
        let alloc = cases
            .iter()
            .flat_map(|c| &c.detail)
            .map(|r| r.alloc_per_cycle_max)
            .max()
            .unwrap_or(0);
        Self {
            mission,
            success: !interrupted && alloc == 0 && cases.iter().all(|c| c.targets_met),
            targets: m.targets.clone(),
            cases,
            alloc_per_cycle_max: alloc,
            interrupted,
            wall_time_s,
            record,
            out,
        }
    }

    /// Prints the figures (stderr) and, with `json`, one JSON line (stdout).
    pub fn print(&self, json: bool) {
        eprintln!(
            "sim {}: {} — alloc/cycle max {}; {:.1} s wall",
            self.mission,
            if self.success { "SUCCESS" } else { "FAILED" },
            self.alloc_per_cycle_max,
            self.wall_time_s
        );
        let verdict = |ok: bool| if ok { "met" } else { "MISSED" };
        for c in &self.cases {
            eprintln!(
                "  case {}: labels right {}/{} ({:.0} %, target {:.0} %: {}); interactions mean \
                 {:.1}, max {} (reference {}: {}); compute per step median {:.0} ms, max {:.0} ms \
                 (target {:.0} ms: {})",
                c.case,
                c.labels_right,
                c.runs,
                100.0 * c.label_rate,
                100.0 * self.targets.label_rate,
                verdict(c.label_rate >= self.targets.label_rate),
                c.interactions_mean,
                c.interactions_max,
                c.reference_interactions,
                verdict(c.interactions_max <= c.reference_interactions as usize),
                c.compute_median_ms,
                c.compute_max_ms,
                self.targets.step_compute_s * 1e3,
                verdict(c.compute_max_ms <= self.targets.step_compute_s * 1e3),
            );
            for r in c.detail.iter().filter(|r| !r.labels_right()) {
                let labels: Vec<String> = r
                    .regions
                    .iter()
                    .map(|g| {
                        format!(
                            "{} {}→{} ({:+.1} cm)",
                            g.name,
                            g.truth,
                            g.label,
                            g.height_m * 100.0
                        )
                    })
                    .collect();
                eprintln!("    seed {}: {}", r.seed, labels.join(", "));
            }
        }
        if let Some(d) = &self.out {
            eprintln!("  clouds and iso-surfaces in {}", d.display());
        }
        if json {
            print_json_line(self);
        }
    }
}

/// One deformability run.
#[derive(Debug, Clone, Serialize)]
pub struct DeformRun {
    /// The case.
    pub case: u32,
    /// Its seed.
    pub seed: u64,
    /// Points of the surface cloud.
    pub cloud_points: usize,
    /// The pushes: where, the dent, β, the foam's true hardness (None: rigid), N.
    pub pushes: Vec<PushFigure>,
    /// The regions the β-field shows (pushes' β grouped by the planner's gap).
    pub regions_found: usize,
    /// The truth's.
    pub regions_true: usize,
    /// β rises as hardness falls over this run's pushes (ties in hardness excluded).
    pub beta_ordered: bool,
    /// The planner's compute of each step (the surface, then each push), ms.
    pub step_ms: Vec<f64>,
    /// Mission time of all pushes, s.
    pub touch_time_s: f64,
    /// Most allocations in one control cycle of any push.
    pub alloc_per_cycle_max: u64,
    /// Stopped by a signal.
    pub interrupted: bool,
}

impl DeformRun {
    /// Pushes the arm made (an unreachable target is none).
    pub fn interactions(&self) -> usize {
        self.pushes
            .iter()
            .filter(|p| p.end != "unreachable")
            .count()
    }
}

/// One push.
#[derive(Debug, Clone, Serialize)]
pub struct PushFigure {
    /// The target, m.
    pub target: [f64; 3],
    /// How the touch ended.
    pub end: &'static str,
    /// The β found (None: no estimate).
    pub beta: Option<f64>,
    /// E(β), m.
    pub error_m: Option<f64>,
    /// The truth under the tip: the foam's hardness, N (None: rigid or no foam).
    pub hardness_n: Option<f64>,
    /// The truth: the region (foam slab) pushed.
    pub region: Option<usize>,
    /// The tip's xy at the end of the push (held), m, from the measured joints.
    pub at: Option<[f64; 2]>,
}

/// One deformability case's figures.
#[derive(Debug, Clone, Serialize)]
pub struct DeformCase {
    /// The case.
    pub case: u32,
    /// Runs.
    pub runs: usize,
    /// Runs with the region count right.
    pub regions_right: usize,
    /// Their fraction.
    pub region_rate: f64,
    /// Pushes per run: mean and max.
    pub pushes_mean: f64,
    /// See `pushes_mean`.
    pub pushes_max: usize,
    /// Runs where β rose as hardness fell.
    pub beta_ordered: usize,
    /// β per nominal hardness (N, 0 for rigid): mean over all pushes of the case.
    pub beta_by_hardness: Vec<(f64, f64)>,
    /// Compute per step, ms: median and max.
    pub compute_median_ms: f64,
    /// See `compute_median_ms`.
    pub compute_max_ms: f64,
    /// Targets met.
    pub targets_met: bool,
    /// The runs.
    pub detail: Vec<DeformRun>,
}

impl DeformCase {
    /// Scores `runs` of `case` against `targets`; `nominal` maps a run's push to its table
    /// hardness (0 for rigid).
    pub fn of(
        case: u32,
        runs: Vec<DeformRun>,
        targets: &DeformTargets,
        nominal: &[(usize, f64)],
    ) -> Self {
        let n = runs.len();
        let right = runs
            .iter()
            .filter(|r| r.regions_found == r.regions_true)
            .count();
        let pushes: Vec<usize> = runs.iter().map(DeformRun::interactions).collect();
        let mut steps: Vec<f64> = runs.iter().flat_map(|r| r.step_ms.clone()).collect();
        let compute_max_ms = steps.iter().copied().fold(0.0, f64::max);
        let ordered = runs.iter().filter(|r| r.beta_ordered).count();
        let mut by: Vec<(f64, f64, usize)> = Vec::new();
        for r in &runs {
            for p in &r.pushes {
                let (Some(beta), Some(region)) = (p.beta, p.region) else {
                    continue;
                };
                let h = nominal
                    .iter()
                    .find(|(k, _)| *k == region)
                    .map_or(f64::NAN, |(_, h)| *h);
                match by.iter_mut().find(|(x, _, _)| *x == h) {
                    Some(e) => {
                        e.1 += beta;
                        e.2 += 1;
                    }
                    None => by.push((h, beta, 1)),
                }
            }
        }
        by.sort_by(|a, b| a.0.total_cmp(&b.0));
        let region_rate = right as f64 / n.max(1) as f64;
        let pushes_max = pushes.iter().copied().max().unwrap_or(0);
        Self {
            case,
            runs: n,
            regions_right: right,
            region_rate,
            pushes_mean: pushes.iter().sum::<usize>() as f64 / n.max(1) as f64,
            pushes_max,
            beta_ordered: ordered,
            beta_by_hardness: by.iter().map(|(h, s, k)| (*h, s / *k as f64)).collect(),
            compute_median_ms: median(&mut steps),
            compute_max_ms,
            targets_met: n > 0
                && region_rate >= targets.region_rate
                && pushes_max <= targets.max_pushes as usize
                && ordered == n
                && compute_max_ms <= targets.step_compute_s * 1e3,
            detail: runs,
        }
    }
}

/// A deform mission's report.
#[derive(Debug, Clone, Serialize)]
pub struct DeformReport {
    /// Mission name.
    pub mission: String,
    /// Every case met its targets, nothing allocated in a cycle, not interrupted.
    pub success: bool,
    /// The targets.
    pub targets: DeformTargets,
    /// The cases.
    pub cases: Vec<DeformCase>,
    /// Most allocations in one control cycle of any push.
    pub alloc_per_cycle_max: u64,
    /// Stopped by a signal.
    pub interrupted: bool,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// The record, if one was written.
    pub record: Option<RecordInfo>,
    /// Where the clouds and pictures went.
    pub out: Option<PathBuf>,
}

impl DeformReport {
    /// Prints the figures (stderr) and, with `json`, one JSON line (stdout).
    pub fn print(&self, json: bool) {
        eprintln!(
            "sim {}: {} — alloc/cycle max {}; {:.1} s wall",
            self.mission,
            if self.success { "SUCCESS" } else { "FAILED" },
            self.alloc_per_cycle_max,
            self.wall_time_s
        );
        let verdict = |ok: bool| if ok { "met" } else { "MISSED" };
        for c in &self.cases {
            let betas: Vec<String> = c
                .beta_by_hardness
                .iter()
                .map(|(h, b)| {
                    if *h == 0.0 {
                        format!("rigid {b:.2}")
                    } else {
                        format!("{h:.0} N {b:.2}")
                    }
                })
                .collect();
            eprintln!(
                "  case {}: regions right {}/{} ({:.0} %, target {:.0} %: {}); pushes mean {:.1}, \
                 max {} (target ≤ {}: {}); β ordered by hardness in {}/{} ({}); β {}; compute \
                 per step median {:.0} ms, max {:.0} ms (target {:.0} ms: {})",
                c.case,
                c.regions_right,
                c.runs,
                100.0 * c.region_rate,
                100.0 * self.targets.region_rate,
                verdict(c.region_rate >= self.targets.region_rate),
                c.pushes_mean,
                c.pushes_max,
                self.targets.max_pushes,
                verdict(c.pushes_max <= self.targets.max_pushes as usize),
                c.beta_ordered,
                c.runs,
                verdict(c.beta_ordered == c.runs),
                betas.join(", "),
                c.compute_median_ms,
                c.compute_max_ms,
                self.targets.step_compute_s * 1e3,
                verdict(c.compute_max_ms <= self.targets.step_compute_s * 1e3),
            );
        }
        if let Some(d) = &self.out {
            eprintln!("  clouds and pictures in {}", d.display());
        }
        if json {
            print_json_line(self);
        }
    }
}
