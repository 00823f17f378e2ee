//! The Table I experiment of annex A: for each obstacle count, the same random worlds are
//! solved by CBP-RRT and LI-RRT and the successes, nodes and times are averaged; also the
//! reference's own Table I for comparison.

use crate::rrt::{Method, PlanConfig, Variant, plan};
use crate::world::random_world;
use serde::Serialize;

/// One row of our Table I: means are over the successful runs only, as in the reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table1Row {
    /// SELECT_INPUT method ("cbp" or "li" when serialised).
    pub method: Method,
    /// Tree variant (remark 3.1).
    pub variant: Variant,
    /// Number of obstacles.
    pub obstacles: usize,
    /// Runs made.
    pub runs: usize,
    /// Runs that found a path.
    pub successes: usize,
    /// Mean tree nodes over successful runs (`None` without any).
    pub mean_nodes: Option<f64>,
    /// Mean samples drawn over successful runs.
    pub mean_iterations: Option<f64>,
    /// Mean planning wall time over successful runs, s.
    pub mean_time_s: Option<f64>,
    /// Mean length of the virtual structure's path over successful runs, m.
    pub mean_path_length_m: Option<f64>,
    /// Least robot-to-obstacle-surface distance over all successful paths, m.
    pub min_clearance_m: Option<f64>,
    /// Successful runs whose path came closer than the clearance (should be 0).
    pub clearance_violations: usize,
}

/// One row of the reference's Table I (annex A, Table I).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReferenceRow {
    /// Method.
    pub method: Method,
    /// Number of obstacles.
    pub obstacles: usize,
    /// Mean nodes.
    pub nodes: f64,
    /// Mean time, s (Python with CVXOPT).
    pub time_s: f64,
    /// Successful runs.
    pub successes: usize,
    /// Runs made.
    pub runs: usize,
}

const fn reference(
    method: Method,
    obstacles: usize,
    nodes: f64,
    time_s: f64,
    successes: usize,
) -> ReferenceRow {
    ReferenceRow {
        method,
        obstacles,
        nodes,
        time_s,
        successes,
        runs: 100,
    }
}

/// The reference's Table I, in its order (annex A, Table I).
pub const REFERENCE_TABLE1: [ReferenceRow; 14] = [
    reference(Method::Li, 0, 33.6, 0.06, 100),
    reference(Method::Cbp, 0, 36.0, 0.06, 100),
    reference(Method::Li, 25, 77.0, 0.26, 100),
    reference(Method::Cbp, 25, 33.6, 2.77, 100),
    reference(Method::Li, 50, 146.4, 0.45, 100),
    reference(Method::Cbp, 50, 38.0, 5.26, 100),
    reference(Method::Li, 100, 1018.8, 2.64, 100),
    reference(Method::Cbp, 100, 51.8, 13.49, 100),
    reference(Method::Li, 150, 6027.8, 15.35, 100),
    reference(Method::Cbp, 150, 106.6, 43.22, 100),
    reference(Method::Li, 200, 30539.6, 95.33, 100),
    reference(Method::Cbp, 200, 183.0, 87.74, 100),
    reference(Method::Li, 250, 93852.1, 311.67, 91),
    reference(Method::Cbp, 250, 388.4, 212.89, 100),
];

/// The obstacle counts of the reference's Table I.
pub const TABLE1_COUNTS: [usize; 7] = [0, 25, 50, 100, 150, 200, 250];

/// The reference row for a method and obstacle count, if the reference has one.
pub fn reference_row(method: Method, obstacles: usize) -> Option<&'static ReferenceRow> {
    REFERENCE_TABLE1
        .iter()
        .find(|r| r.method == method && r.obstacles == obstacles)
}

/// Seed of the world and the sampler for a run: fixed by the obstacle count and the run index
/// alone, so both methods and every later experiment see the same worlds.
pub fn seed_for(obstacles: usize, run: usize) -> u64 {
    (obstacles as u64) * 1_000_000 + run as u64
}

/// Runs the experiment: for every count and run index, one random world (annex A §IV) solved
/// by LI-RRT and CBP-RRT with `base` (its method and seed are set per run). `progress(done,
/// total)` is called after every plan. Rows come count by count, LI before CBP as in Table I.
pub fn table1(
    counts: &[usize],
    runs: usize,
    base: &PlanConfig,
    progress: impl FnMut(usize, usize),
) -> Vec<Table1Row> {
    let combos = [(Method::Li, base.variant), (Method::Cbp, base.variant)];
    compare(counts, runs, &combos, base, progress)
}

/// The same experiment for any (method, variant) pairs, e.g. to compare the variants of remark
/// 3.1 on the same worlds. Rows come count by count, in the order of `combos`.
pub fn compare(
    counts: &[usize],
    runs: usize,
    combos: &[(Method, Variant)],
    base: &PlanConfig,
    mut progress: impl FnMut(usize, usize),
) -> Vec<Table1Row> {
    let methods = combos;
    let total = counts.len() * runs * methods.len();
    let mut done = 0;
    let mut rows = Vec::new();
    for &obstacles in counts {
        let mut acc: Vec<Acc> = methods.iter().map(|_| Acc::default()).collect();
        for run in 0..runs {
            let seed = seed_for(obstacles, run);
            let world = random_world(obstacles, seed);
            for (m, (method, variant)) in methods.iter().enumerate() {
                let cfg = PlanConfig {
                    method: *method,
                    variant: *variant,
                    seed,
                    keep_tree: false,
                    ..*base
                };
                let result = world
                    .as_ref()
                    .map_err(Clone::clone)
                    .and_then(|w| plan(w, &cfg).map_err(|e| e.to_string()));
                match result {
                    Ok(r) if r.success => {
                        let a = &mut acc[m];
                        a.successes += 1;
                        a.nodes += r.nodes as f64;
                        a.iterations += r.iterations as f64;
                        a.time += r.time_s;
                        a.length += r.path_length_m;
                        let c = r
                            .min_clearance
                            .iter()
                            .copied()
                            .fold(f64::INFINITY, f64::min);
                        a.min_clearance = a.min_clearance.min(c);
                        a.violations += usize::from(!r.clearance_ok);
                    }
                    Ok(_) => {}
                    Err(e) => log::warn!("{} obstacles, run {run}: {e}", obstacles),
                }
                done += 1;
                progress(done, total);
            }
        }
        for (m, (method, variant)) in methods.iter().enumerate() {
            let a = &acc[m];
            let mean = |v: f64| (a.successes > 0).then(|| v / a.successes as f64);
            rows.push(Table1Row {
                method: *method,
                variant: *variant,
                obstacles,
                runs,
                successes: a.successes,
                mean_nodes: mean(a.nodes),
                mean_iterations: mean(a.iterations),
                mean_time_s: mean(a.time),
                mean_path_length_m: mean(a.length),
                min_clearance_m: (a.successes > 0 && a.min_clearance.is_finite())
                    .then_some(a.min_clearance),
                clearance_violations: a.violations,
            });
        }
    }
    rows
}

/// Sums of one method at one count.
#[derive(Debug)]
struct Acc {
    successes: usize,
    nodes: f64,
    iterations: f64,
    time: f64,
    length: f64,
    min_clearance: f64,
    violations: usize,
}

impl Default for Acc {
    fn default() -> Self {
        Self {
            successes: 0,
            nodes: 0.0,
            iterations: 0.0,
            time: 0.0,
            length: 0.0,
            min_clearance: f64::INFINITY,
            violations: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_table_matches_the_annex() {
        let r = reference_row(Method::Li, 200).expect("row");
        assert_eq!((r.nodes, r.time_s, r.successes), (30539.6, 95.33, 100));
        let r = reference_row(Method::Cbp, 250).expect("row");
        assert_eq!((r.nodes, r.time_s, r.successes), (388.4, 212.89, 100));
        assert_eq!(
            reference_row(Method::Li, 250).map(|r| r.successes),
            Some(91)
        );
        for c in TABLE1_COUNTS {
            assert!(
                reference_row(Method::Li, c).is_some() && reference_row(Method::Cbp, c).is_some()
            );
        }
    }

    #[test]
    fn small_experiment_counts_and_reports_progress() {
        let mut calls = Vec::new();
        let cfg = PlanConfig {
            max_nodes: 20_000,
            ..PlanConfig::default()
        };
        let rows = table1(&[0, 10], 2, &cfg, |d, t| calls.push((d, t)));
        assert_eq!(calls.len(), 8);
        assert_eq!(calls.last(), Some(&(8, 8)));
        assert_eq!(rows.len(), 4);
        assert_eq!((rows[0].method, rows[1].method), (Method::Li, Method::Cbp));
        for r in &rows {
            assert_eq!(r.runs, 2);
            assert_eq!(r.successes, 2, "{r:?}");
            assert_eq!(r.clearance_violations, 0);
            assert!(r.mean_nodes.is_some_and(|n| n >= 2.0));
        }
        let json = serde_json::to_string(&rows[1]).expect("json");
        assert!(json.contains("\"method\":\"cbp\""), "{json}");
    }
}
