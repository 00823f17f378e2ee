//! The figures of an `xview` mission: success at the operating point, the error distribution,
//! the PR curve against the consistency threshold (annex G Fig. 7a) and the time per frame per
//! stage (annex G Table I).

use serde::Serialize;
use settings::xview::{XviewMission, XviewSetup};

use super::run::TrialFigures;

/// The target: at least this share of trials localized within the radius.
pub const TARGET_SUCCESS_RATE: f64 = 0.85;
/// The target: at most this per frame, ms (the reference: 371 ms on Airsim).
pub const TARGET_MS_PER_FRAME: f64 = 50.0;

/// Median and 90th percentile of a sample.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    /// Values in the sample.
    pub n: usize,
    /// Median (nearest rank).
    pub median: Option<f64>,
    /// 90th percentile (nearest rank).
    pub p90: Option<f64>,
    /// Largest.
    pub max: Option<f64>,
}

impl Spread {
    /// Of `values` (non-finite ones left out).
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        // Nearest rank: the smallest value with at least q of the sample at or below it.
        let rank = |q: f64| {
            (!v.is_empty()).then(|| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1])
        };
        Self {
            n: v.len(),
            median: rank(0.5),
            p90: rank(0.9),
            max: v.last().copied(),
        }
    }
}

/// One point of the PR curve.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PrPoint {
    /// Consistency threshold t_c, m.
    pub threshold: f64,
    /// Of the accepted localizations, the share within the radius; `None` when none was
    /// accepted.
    pub precision: Option<f64>,
    /// Of all trials, the share accepted and within the radius.
    pub recall: f64,
    /// Localizations accepted.
    pub accepted: usize,
}

/// The time per frame per stage, ms.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct StageSpreads {
    /// Blob extraction.
    pub blob_extraction: Spread,
    /// Graph building.
    pub graph_building: Spread,
    /// Descriptors.
    pub descriptors: Spread,
    /// Matching.
    pub matching: Spread,
    /// Back-end.
    pub back_end: Spread,
    /// Sum of the stages.
    pub total: Spread,
}

/// The mission's report.
#[derive(Debug, Clone, Serialize)]
pub struct XviewReport {
    /// Mission name.
    pub mission: String,
    /// `aerial_ground`, `aerial_in_ground` or `forward_rear`.
    pub setup: XviewSetup,
    /// Both targets met.
    pub success: bool,
    /// Trials run.
    pub trials: usize,
    /// Trials localized within the radius at the operating point.
    pub successes: usize,
    /// `successes / trials`.
    pub success_rate: f64,
    /// The radius, m (t_L).
    pub success_radius_m: f64,
    /// The operating point, m (t_c).
    pub consistency_threshold_m: f64,
    /// Precision at the operating point.
    pub precision: Option<f64>,
    /// Trials with an estimate within the radius, whatever its score.
    pub within_radius_any_score: usize,
    /// Trials X-View declined (no estimate).
    pub declined: usize,
    /// Error of every estimate in the database's map, m (success is scored on it).
    pub error_m: Spread,
    /// Error of every estimate in the world, m (the map's own drift included).
    pub world_error_m: Spread,
    /// Trials localized within the radius in the world (the map's drift counted as error), at
    /// the operating point.
    pub world_successes: usize,
    /// The database map's drift from the world at the query's true last place, m.
    pub map_drift_m: Spread,
    /// Error of the estimates accepted at the operating point, m.
    pub error_accepted_m: Spread,
    /// The PR curve against t_c.
    pub pr_curve: Vec<PrPoint>,
    /// Time per frame per stage, ms (the last query frame of each localized trial).
    pub time_per_frame_ms: StageSpreads,
    /// The targets the success flag checks.
    pub targets: Targets,
    /// Pictures written.
    pub pictures: Vec<String>,
    /// Wall time of the whole mission, s.
    pub wall_time_s: f64,
    /// Every trial.
    pub runs: Vec<TrialFigures>,
}

/// The targets.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Targets {
    /// Least success rate.
    pub success_rate: f64,
    /// Most median total time per frame, ms.
    pub ms_per_frame: f64,
}

fn accepted_at(r: &TrialFigures, t_c: f64) -> bool {
    r.localized && r.consistency_m.is_some_and(|c| c <= t_c)
}

fn correct(r: &TrialFigures, t_l: f64) -> bool {
    r.error_m.is_some_and(|e| e <= t_l)
}

/// The PR point at threshold `t_c`.
pub fn pr_point(runs: &[TrialFigures], t_c: f64, t_l: f64) -> PrPoint {
    let accepted: Vec<_> = runs.iter().filter(|r| accepted_at(r, t_c)).collect();
    let good = accepted.iter().filter(|r| correct(r, t_l)).count();
    PrPoint {
        threshold: t_c,
        precision: (!accepted.is_empty()).then(|| good as f64 / accepted.len() as f64),
        recall: if runs.is_empty() {
            0.0
        } else {
            good as f64 / runs.len() as f64
        },
        accepted: accepted.len(),
    }
}

impl XviewReport {
    /// Scores `runs` of mission `name`.
    pub fn of(
        name: &str,
        m: &XviewMission,
        runs: Vec<TrialFigures>,
        pictures: Vec<String>,
        wall_time_s: f64,
    ) -> Self {
        let (t_c, t_l) = (m.consistency_threshold_m, m.success_radius_m);
        let op = pr_point(&runs, t_c, t_l);
        let successes = runs
            .iter()
            .filter(|r| accepted_at(r, t_c) && correct(r, t_l))
            .count();
        let times: Vec<_> = runs.iter().filter_map(|r| r.times_ms).collect();
        let stage = |f: fn(&super::run::FrameTimesMs) -> f64| Spread::of(times.iter().map(f));
        let time_per_frame_ms = StageSpreads {
            blob_extraction: stage(|t| t.blob_extraction),
            graph_building: stage(|t| t.graph_building),
            descriptors: stage(|t| t.descriptors),
            matching: stage(|t| t.matching),
            back_end: stage(|t| t.back_end),
            total: stage(|t| t.total),
        };
        let success_rate = if runs.is_empty() {
            0.0
        } else {
            successes as f64 / runs.len() as f64
        };
        let success = !runs.is_empty()
            && success_rate >= TARGET_SUCCESS_RATE
            && time_per_frame_ms
                .total
                .median
                .is_some_and(|t| t <= TARGET_MS_PER_FRAME);
        Self {
            mission: name.to_string(),
            setup: m.setup,
            success,
            trials: runs.len(),
            successes,
            success_rate,
            success_radius_m: t_l,
            consistency_threshold_m: t_c,
            precision: op.precision,
            within_radius_any_score: runs.iter().filter(|r| correct(r, t_l)).count(),
            declined: runs.iter().filter(|r| !r.localized).count(),
            error_m: Spread::of(runs.iter().filter_map(|r| r.error_m)),
            world_error_m: Spread::of(runs.iter().filter_map(|r| r.world_error_m)),
            world_successes: runs
                .iter()
                .filter(|r| accepted_at(r, t_c) && r.world_error_m.is_some_and(|e| e <= t_l))
                .count(),
            map_drift_m: Spread::of(runs.iter().map(|r| r.map_drift_m)),
            error_accepted_m: Spread::of(
                runs.iter()
                    .filter(|r| accepted_at(r, t_c))
                    .filter_map(|r| r.error_m),
            ),
            pr_curve: m
                .pr_thresholds_m
                .iter()
                .map(|&t| pr_point(&runs, t, t_l))
                .collect(),
            time_per_frame_ms,
            targets: Targets {
                success_rate: TARGET_SUCCESS_RATE,
                ms_per_frame: TARGET_MS_PER_FRAME,
            },
            pictures,
            wall_time_s,
            runs,
        }
    }

    /// Prints the report: JSON on one line, or a summary.
    pub fn print(&self, json: bool) {
        if json {
            crate::report::print_json_line(self);
            return;
        }
        let f = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.2}"));
        println!(
            "{}: {} of {} trials localized within {} m at t_c = {} m ({:.1} %; precision {}); \
             {} within the radius at any score, {} declined",
            self.mission,
            self.successes,
            self.trials,
            self.success_radius_m,
            self.consistency_threshold_m,
            self.success_rate * 100.0,
            f(self.precision),
            self.within_radius_any_score,
            self.declined
        );
        println!(
            "error in the database's map: median {} m, p90 {} m (accepted: median {} m, p90 {} m)",
            f(self.error_m.median),
            f(self.error_m.p90),
            f(self.error_accepted_m.median),
            f(self.error_accepted_m.p90)
        );
        println!(
            "error in the world: median {} m, p90 {} m, {} within the radius at t_c; the map's \
             drift there: median {} m, p90 {} m",
            f(self.world_error_m.median),
            f(self.world_error_m.p90),
            self.world_successes,
            f(self.map_drift_m.median),
            f(self.map_drift_m.p90)
        );
        for p in &self.pr_curve {
            println!(
                "t_c {:5.1} m: accepted {:3}, precision {}, recall {:.2}",
                p.threshold,
                p.accepted,
                f(p.precision),
                p.recall
            );
        }
        let t = &self.time_per_frame_ms;
        for (name, s) in [
            ("blob extraction", t.blob_extraction),
            ("graph building", t.graph_building),
            ("descriptors", t.descriptors),
            ("matching", t.matching),
            ("back-end", t.back_end),
            ("total", t.total),
        ] {
            println!("{name:>16}: median {} ms, p90 {} ms", f(s.median), f(s.p90));
        }
        for p in &self.pictures {
            println!("picture: {p}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_percentiles() {
        let s = Spread::of((1..=10).map(f64::from));
        assert_eq!(s.median, Some(5.0));
        assert_eq!(s.p90, Some(9.0));
        assert_eq!(s.max, Some(10.0));
        let e = Spread::of([f64::NAN]);
        assert_eq!((e.n, e.median), (0, None));
    }
}
