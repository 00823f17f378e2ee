//! The figures of a `registration` mission: per realization and set-up the minimal number of
//! scans that registers reliably (annex F table II) beside the reference's, the time per stage
//! per registration (table III), and the targets.

use ::registration::{Method, StageTimes};
use serde::Serialize;
use settings::registration::RegistrationMission;
use sim_hal::site::ugv::Setup;

use super::sweep::{SizeResult, Sweep};

/// Annex F table II: the minimal scans per realization (table I's order, [`Method::ALL`]) in
/// the basic, intermediate and complex set-ups, outdoors (Montelibretti, M) and indoors
/// (Dortmund, D); `None` is N/A (never reliable).
/// Minimal scans in the basic, intermediate and complex set-ups.
type SetupScans = [Option<u32>; 3];

const TABLE_II: [(Method, SetupScans, SetupScans); 11] = [
    (
        Method::Fpfh,
        [Some(1), Some(45), Some(60)],
        [Some(2), None, None],
    ),
    (Method::FpfhGr, [None, None, None], [None, None, None]),
    (
        Method::FpfhFgr,
        [Some(1), Some(50), Some(54)],
        [Some(3), None, None],
    ),
    (
        Method::FpfhFgrGr,
        [Some(60), Some(60), Some(43)],
        [Some(3), None, None],
    ),
    (
        Method::Shot,
        [Some(1), Some(10), Some(36)],
        [Some(1), Some(1), Some(3)],
    ),
    (
        Method::ShotGr,
        [Some(1), Some(1), Some(36)],
        [Some(1), Some(1), Some(7)],
    ),
    (
        Method::ShotFgr,
        [Some(1), Some(35), Some(35)],
        [Some(1), Some(12), None],
    ),
    (
        Method::ShotFgrGr,
        [Some(1), Some(29), Some(28)],
        [Some(1), Some(12), None],
    ),
    (Method::FpfhSeg, [None, None, None], [None, None, None]),
    (Method::ShotSeg, [None, None, None], [None, None, None]),
    (Method::EsfSeg, [None, None, None], [None, None, None]),
];

/// Annex F table III: the total per LiDAR scan in the complex outdoor experiment, ms, on one
/// core of an i7-4600U (its "Seg" column is ESF on segments).
const TABLE_III_TOTAL_MS: [(Method, f64); 9] = [
    (Method::Fpfh, 574.07),
    (Method::FpfhGr, 254.27),
    (Method::FpfhFgr, 575.67),
    (Method::FpfhFgrGr, 251.58),
    (Method::Shot, 2926.01),
    (Method::ShotGr, 2031.68),
    (Method::ShotFgr, 2992.94),
    (Method::ShotFgrGr, 2137.95),
    (Method::EsfSeg, 545.14),
];

/// The speed target: at most this fraction of table III's total per scan.
pub const SPEED_FRACTION: f64 = 0.1;

/// The reference's minimal scans for `method` in `setup` on the site `outdoor` or `indoor`.
pub fn reference_min_scans(method: Method, setup: Setup, site: &str) -> Option<u32> {
    let col = match setup {
        Setup::Basic => 0,
        Setup::Intermediate => 1,
        Setup::Complex => 2,
    };
    TABLE_II
        .iter()
        .find(|(m, _, _)| *m == method)
        .and_then(|(_, outdoor, indoor)| {
            if site == "indoor" {
                indoor[col]
            } else {
                outdoor[col]
            }
        })
}

fn reference_total_ms(method: Method) -> Option<f64> {
    TABLE_III_TOTAL_MS
        .iter()
        .find(|(m, _)| *m == method)
        .map(|(_, t)| *t)
}

/// Mean and standard deviation of a stage, ms.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct MeanSd {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub sd: f64,
}

impl MeanSd {
    fn of(v: impl Iterator<Item = f64> + Clone) -> Option<Self> {
        let n = v.clone().count();
        if n == 0 {
            return None;
        }
        let mean = v.clone().sum::<f64>() / n as f64;
        let var = if n > 1 {
            v.map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        Some(Self {
            mean,
            sd: var.sqrt(),
        })
    }
}

/// Table III's rows for one realization in one set-up, over every registration made.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StageSummary {
    /// Registrations timed.
    pub registrations: usize,
    /// Down-sampling, normals, ground removal, key-points or segments.
    pub keypoints: MeanSd,
    /// Descriptors.
    pub descriptors: MeanSd,
    /// Matching.
    pub matching: MeanSd,
    /// RANSAC or FGR.
    pub estimation: MeanSd,
    /// ICP.
    pub refinement: MeanSd,
    /// All of it.
    pub total: MeanSd,
}

impl StageSummary {
    fn of(times: &[StageTimes]) -> Option<Self> {
        let s = |f: fn(&StageTimes) -> f64| MeanSd::of(times.iter().map(f));
        Some(Self {
            registrations: times.len(),
            keypoints: s(|t| t.keypoints)?,
            descriptors: s(|t| t.descriptors)?,
            matching: s(|t| t.matching)?,
            estimation: s(|t| t.estimation)?,
            refinement: s(|t| t.refinement)?,
            total: s(|t| t.total)?,
        })
    }
}

/// One realization in one set-up.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    /// Table I's name.
    pub method: Method,
    /// `basic`, `intermediate` or `complex`.
    pub setup: &'static str,
    /// The smallest sub-map that registered reliably, scans (`None`: none of the sizes tried).
    pub min_scans: Option<u32>,
    /// The reference's (annex F table II; `None` is its N/A).
    pub reference_min_scans: Option<u32>,
    /// The sizes registered.
    pub sizes: Vec<SizeResult>,
    /// Time per stage per registration, ms (`None`: no registration returned). Outside the
    /// basic set-up the UAV map is prepared once per trial, so these are the sub-map's stages
    /// and the registration's.
    pub time_ms: Option<StageSummary>,
    /// The one-time preparation of the fixed UAV map per trial (down-sampling, normals,
    /// features, descriptors), ms; `None` in the basic set-up, whose crop follows the sub-map.
    pub map_preparation_ms: Option<MeanSd>,
    /// False when a stop request cut it short.
    pub complete: bool,
}

/// An issue target, as measured.
#[derive(Debug, Clone, Serialize)]
pub struct Target {
    /// What it asks.
    pub target: String,
    /// What was measured.
    pub measured: String,
    /// Met.
    pub met: bool,
}

/// The mission's report.
#[derive(Debug, Clone, Serialize)]
pub struct RegistrationReport {
    /// Mission name.
    pub mission: String,
    /// `outdoor` or `indoor`.
    pub site: String,
    /// Trials, seeds `seed` ... `seed + trials - 1`.
    pub trials: u32,
    /// First trial seed.
    pub seed: u64,
    /// Success bounds: translation m, rotation degrees, reliable fraction.
    pub bounds: (f64, f64, f64),
    /// Logical cores the registrations ran on (rayon's pool).
    pub cores: usize,
    /// Every realization in every set-up.
    pub cells: Vec<Cell>,
    /// The targets the mission measured.
    pub targets: Vec<Target>,
    /// Some target was measured and every one measured was met (a mission whose realizations
    /// and set-ups no target applies to measures only, and does not succeed vacuously).
    pub success: bool,
    /// Every cell ran to its end (no stop request).
    pub complete: bool,
    /// The pictures written.
    pub pictures: Vec<String>,
    /// Wall time of the whole mission, s.
    pub wall_time_s: f64,
}

impl RegistrationReport {
    /// The report of `sweeps`, one per (realization, set-up).
    pub fn of(
        name: &str,
        seed: u64,
        m: &RegistrationMission,
        sweeps: Vec<(Method, Setup, Sweep)>,
        wall_time_s: f64,
    ) -> Self {
        let cells: Vec<Cell> = sweeps
            .into_iter()
            .map(|(method, setup, s)| Cell {
                method,
                setup: setup.name(),
                min_scans: s.min_scans,
                reference_min_scans: reference_min_scans(method, setup, &m.site),
                time_ms: StageSummary::of(&s.times),
                map_preparation_ms: MeanSd::of(s.map_preparation_ms.iter().copied()),
                sizes: s.sizes,
                complete: s.complete,
            })
            .collect();
        let targets = targets(&cells, m);
        Self {
            mission: name.to_string(),
            site: m.site.clone(),
            trials: m.trials,
            seed,
            bounds: (m.max_translation_m, m.max_rotation_deg, m.reliable_fraction),
            cores: rayon::current_num_threads(),
            success: all_met(&targets),
            complete: cells.iter().all(|c| c.complete),
            cells,
            targets,
            pictures: Vec::new(),
            wall_time_s,
        }
    }

    /// Prints the report: JSON on one line, or tables.
    pub fn print(&self, json: bool) {
        if json {
            crate::report::print_json_line(self);
            return;
        }
        let scans = |v: Option<u32>| v.map_or("N/A".to_string(), |n| n.to_string());
        println!(
            "{} ({}, {} trials from seed {}): reliable = within {} m and {}° in {:.0} % of \
             the trials{}",
            self.mission,
            self.site,
            self.trials,
            self.seed,
            self.bounds.0,
            self.bounds.1,
            self.bounds.2 * 100.0,
            if self.complete {
                ""
            } else {
                " (STOPPED: incomplete)"
            }
        );
        println!(
            "{:<12} {:<13} {:>9} {:>9} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
            "method",
            "set-up",
            "min scans",
            "reference",
            "keypts ms",
            "descr ms",
            "match ms",
            "estim ms",
            "icp ms",
            "total ms",
            "map ms"
        );
        for c in &self.cells {
            let t = |f: fn(&StageSummary) -> MeanSd| {
                c.time_ms
                    .as_ref()
                    .map_or("-".to_string(), |s| format!("{:.0}", f(s).mean))
            };
            println!(
                "{:<12} {:<13} {:>9} {:>9} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
                c.method.name(),
                c.setup,
                scans(c.min_scans),
                scans(c.reference_min_scans),
                t(|s| s.keypoints),
                t(|s| s.descriptors),
                t(|s| s.matching),
                t(|s| s.estimation),
                t(|s| s.refinement),
                t(|s| s.total),
                c.map_preparation_ms
                    .map_or("-".to_string(), |p| format!("{:.0}", p.mean)),
            );
        }
        if self.targets.is_empty() {
            println!(
                "no target of the issue applies to these realizations and set-ups: measured only, \
                 not a success"
            );
        }
        for t in &self.targets {
            println!(
                "target {}: {} ({})",
                t.target,
                t.measured,
                if t.met { "met" } else { "MISSED" }
            );
        }
        for p in &self.pictures {
            println!("wrote {p}");
        }
    }
}

/// Whether the targets make a success: at least one, and all met.
fn all_met(targets: &[Target]) -> bool {
    !targets.is_empty() && targets.iter().all(|t| t.met)
}

/// The targets the mission's cells can answer.
fn targets(cells: &[Cell], m: &RegistrationMission) -> Vec<Target> {
    let mut out = Vec::new();
    // The for SHOT; ours are held to the same.
    let reliable = [(Method::Shot, "SHOT with RANSAC")]
        .into_iter()
        .chain(Method::OURS.map(|m| (m, m.name())));
    for (method, label) in reliable {
        let shot: Vec<&Cell> = cells.iter().filter(|c| c.method == method).collect();
        if shot.is_empty() {
            continue;
        }
        let measured = shot
            .iter()
            .map(|c| {
                format!(
                    "{}: {}",
                    c.setup,
                    c.min_scans
                        .map_or("never reliable".to_string(), |n| format!("{n} scans"))
                )
            })
            .collect::<Vec<_>>()
            .join(", ");
        out.push(Target {
            target: format!(
                "{label} registers reliably in every set-up run ({})",
                m.site
            ),
            measured,
            met: shot.iter().all(|c| c.min_scans.is_some()),
        });
    }
    // Table III is the complex outdoor experiment; the same bound is applied indoors.
    for c in cells.iter().filter(|c| c.setup == Setup::Complex.name()) {
        let (Some(reference), Some(t)) = (reference_total_ms(c.method), c.time_ms) else {
            continue;
        };
        let bound = reference * SPEED_FRACTION;
        out.push(Target {
            target: format!(
                "{} complex: total per registration at most 1/10 of table III's {reference} ms \
                 = {bound:.1} ms",
                c.method.name()
            ),
            measured: format!(
                "{:.1} ± {:.1} ms over {} registrations on {} cores, the UAV map prepared once \
                 per trial in {}",
                t.total.mean,
                t.total.sd,
                t.registrations,
                rayon::current_num_threads(),
                c.map_preparation_ms.map_or("-".to_string(), |p| format!(
                    "{:.0} ± {:.0} ms",
                    p.mean, p.sd
                ))
            ),
            met: t.total.mean <= bound,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_ii_reads_by_site_and_setup() {
        assert_eq!(
            reference_min_scans(Method::Shot, Setup::Complex, "outdoor"),
            Some(36)
        );
        assert_eq!(
            reference_min_scans(Method::Shot, Setup::Complex, "indoor"),
            Some(3)
        );
        assert_eq!(
            reference_min_scans(Method::Fpfh, Setup::Intermediate, "indoor"),
            None
        );
        // Every realization has its row, in table I's order.
        for (i, m) in Method::ALL.iter().enumerate() {
            assert_eq!(TABLE_II[i].0, *m);
        }
    }

    #[test]
    fn success_needs_a_target_and_every_target_met() {
        let target = |met| Target {
            target: "t".into(),
            measured: "m".into(),
            met,
        };
        assert!(!all_met(&[]));
        assert!(all_met(&[target(true), target(true)]));
        assert!(!all_met(&[target(true), target(false)]));
    }

    #[test]
    fn mean_and_sample_sd() {
        let s = MeanSd::of([1.0, 2.0, 3.0].into_iter()).expect("three values");
        assert!((s.mean - 2.0).abs() < 1e-12 && (s.sd - 1.0).abs() < 1e-12);
        assert!(MeanSd::of(std::iter::empty::<f64>()).is_none());
    }
}
