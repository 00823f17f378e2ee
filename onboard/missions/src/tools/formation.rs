//! `onboard formation`: the CBP-RRT formation planner (annex A) on a world file, and the
//! Table I experiment against the LI-RRT baseline.

use std::io::Write as _;
use std::path::Path;
use std::time::Instant;

use formation::bench::{Table1Row, compare, reference_row, table1};
use formation::{Method, PlanConfig, Variant, World};
use pictures::{FormationPictureOptions, formation_plan_picture};
use serde_json::json;

use crate::error::MissionError;

/// How `onboard formation plan` searches.
#[derive(Debug, Clone, Copy)]
pub struct PlanOptions {
    /// SELECT_INPUT method.
    pub method: Method,
    /// RRT variant.
    pub variant: Variant,
    /// Seed of the tree.
    pub seed: u64,
    /// Wall-time budget, s.
    pub time_limit_s: f64,
}

/// Plans on `world_path` and reports; exit 0 when a plan was found, 1 when not.
pub fn plan(
    world_path: &Path,
    o: &PlanOptions,
    json: bool,
    svg: Option<&Path>,
) -> Result<bool, MissionError> {
    let (method, variant) = (o.method, o.variant);
    let world = World::load(world_path).map_err(|e| MissionError::Usage(e.to_string()))?;
    // A picture that cannot be written is found now, not after the search.
    let picture = crate::run_sim::PictureTarget::open(svg)?;
    let cfg = PlanConfig {
        method,
        variant,
        seed: o.seed,
        time_limit_s: Some(o.time_limit_s),
        ..PlanConfig::default()
    };
    let result = formation::plan(&world, &cfg).map_err(|e| {
        MissionError::Usage(format!("--time-limit or {}: {e}", world_path.display()))
    })?;
    let timed_out = !result.success && result.time_s >= o.time_limit_s;
    eprintln!(
        "{} {:?} on {}: {}{} — {} nodes, {} samples, {:.3} s, path {:.1} m, min clearance {:.3} m (required {:.2} m)",
        method.name(),
        variant,
        world_path.display(),
        if result.success { "found" } else { "NOT found" },
        if timed_out {
            format!(" (time limit of {} s reached)", o.time_limit_s)
        } else {
            String::new()
        },
        result.nodes,
        result.iterations,
        result.time_s,
        result.path_length_m,
        result
            .min_clearance
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min),
        world.clearance,
    );
    if let Some(p) = &picture {
        p.write(&formation_plan_picture(
            &world,
            Some(&result),
            &FormationPictureOptions::default(),
        ))?;
    }
    if json {
        let path: Vec<[f64; 3]> = result
            .path
            .iter()
            .map(|s| [s.q[0], s.q[1], s.q[2]])
            .collect();
        let robots: Vec<_> = result
            .min_clearance
            .iter()
            .enumerate()
            .map(|(i, c)| json!({ "robot": i, "min_clearance_m": c }))
            .collect();
        let v = json!({
            "success": result.success,
            "timed_out": timed_out,
            "method": method.name(),
            "variant": result.variant,
            "nodes": result.nodes,
            "iterations": result.iterations,
            "time_s": result.time_s,
            "path_length_m": result.path_length_m,
            "max_formation_error_m": result.max_formation_error_m,
            "clearance_ok": result.clearance_ok,
            "robots": robots,
            "path": path,
        });
        println!("{v}");
    }
    Ok(result.success)
}

fn progress_bar(start: Instant) -> impl FnMut(usize, usize) {
    move |done, total| {
        let width = 40;
        let filled = done * width / total.max(1);
        eprint!(
            "\r[{}{}] {done}/{total} plans, {:.0} s",
            "#".repeat(filled),
            " ".repeat(width - filled),
            start.elapsed().as_secs_f64()
        );
        let _ = std::io::stderr().flush();
    }
}

fn variant_name(v: Variant) -> &'static str {
    match v {
        Variant::Rrt => "rrt",
        Variant::BiRrt => "birrt",
        Variant::RrtStar => "rrtstar",
    }
}

/// The variants of remark 3.1 for both methods on the same generated worlds.
pub fn variants(counts: &[usize], runs: usize, json: bool) -> Result<bool, MissionError> {
    if runs == 0 || counts.is_empty() {
        return Err(MissionError::Usage(
            "--runs must be at least 1 and --obstacles must list at least one count".into(),
        ));
    }
    let combos: Vec<(Method, Variant)> = [Method::Li, Method::Cbp]
        .into_iter()
        .flat_map(|m| [Variant::Rrt, Variant::BiRrt, Variant::RrtStar].map(|v| (m, v)))
        .collect();
    let start = Instant::now();
    let rows: Vec<Table1Row> = compare(
        counts,
        runs,
        &combos,
        &PlanConfig::default(),
        progress_bar(start),
    );
    eprintln!();
    let fmt = |v: Option<f64>, p: usize| v.map_or_else(|| "-".to_string(), |x| format!("{x:.p$}"));
    eprintln!(
        "{:<8} {:<8} {:>9} {:>9} {:>11} {:>10} {:>12}",
        "method", "variant", "obstacles", "ok/runs", "mean nodes", "mean time", "path length"
    );
    for r in &rows {
        eprintln!(
            "{:<8} {:<8} {:>9} {:>9} {:>11} {:>9}s {:>11}m",
            r.method.name(),
            variant_name(r.variant),
            r.obstacles,
            format!("{}/{}", r.successes, r.runs),
            fmt(r.mean_nodes, 1),
            fmt(r.mean_time_s, 3),
            fmt(r.mean_path_length_m, 1)
        );
    }
    eprintln!("total {:.1} s", start.elapsed().as_secs_f64());
    if json {
        let rows: Vec<_> = rows
            .iter()
            .map(|r| {
                json!({
                    "method": r.method.name(), "variant": variant_name(r.variant), "obstacles": r.obstacles,
                    "runs": r.runs, "successes": r.successes, "mean_nodes": r.mean_nodes,
                    "mean_time_s": r.mean_time_s, "mean_path_length_m": r.mean_path_length_m,
                    "min_clearance_m": r.min_clearance_m, "clearance_violations": r.clearance_violations,
                })
            })
            .collect();
        println!("{}", json!({ "rows": rows }));
    }
    Ok(true)
}

/// The Table I experiment: both methods on the same generated worlds.
pub fn bench(
    counts: &[usize],
    runs: usize,
    sample_margin_m: Option<f64>,
    json: bool,
) -> Result<bool, MissionError> {
    if runs == 0 || counts.is_empty() {
        return Err(MissionError::Usage(
            "--runs must be at least 1 and --obstacles must list at least one count".into(),
        ));
    }
    let base = PlanConfig {
        sample_margin_m,
        ..PlanConfig::default()
    };
    base.validate()
        .map_err(|e| MissionError::Usage(format!("--sample-margin: {e}")))?;
    let start = Instant::now();
    let rows = table1(counts, runs, &base, progress_bar(start));
    eprintln!();
    let fmt = |v: Option<f64>, p: usize| v.map_or_else(|| "-".to_string(), |x| format!("{x:.p$}"));
    eprintln!(
        "{:<8} {:>9} {:>9} {:>11} {:>10} | {:>9} {:>11} {:>10}",
        "method",
        "obstacles",
        "ok/runs",
        "mean nodes",
        "mean time",
        "ref ok",
        "ref nodes",
        "ref time"
    );
    for r in &rows {
        let reference = reference_row(r.method, r.obstacles);
        eprintln!(
            "{:<8} {:>9} {:>9} {:>11} {:>9}s | {:>9} {:>11} {:>9}s",
            if r.method == Method::Cbp {
                "CBP-RRT"
            } else {
                "LI-RRT"
            },
            r.obstacles,
            format!("{}/{}", r.successes, r.runs),
            fmt(r.mean_nodes, 1),
            fmt(r.mean_time_s, 3),
            reference.map_or_else(|| "-".into(), |x| format!("{}/{}", x.successes, x.runs)),
            fmt(reference.map(|x| x.nodes), 1),
            fmt(reference.map(|x| x.time_s), 2),
        );
    }
    eprintln!("total {:.1} s", start.elapsed().as_secs_f64());
    if json {
        let rows: Vec<_> = rows
            .iter()
            .map(|r| {
                json!({
                    "method": r.method.name(),
                    "obstacles": r.obstacles,
                    "runs": r.runs,
                    "successes": r.successes,
                    "mean_nodes": r.mean_nodes,
                    "mean_time_s": r.mean_time_s,
                    "min_clearance_m": r.min_clearance_m,
                    "clearance_violations": r.clearance_violations,
                    "reference": reference_row(r.method, r.obstacles).map(|x| json!({
                        "successes": x.successes, "runs": x.runs, "mean_nodes": x.nodes, "mean_time_s": x.time_s
                    })),
                })
            })
            .collect();
        println!("{}", json!({ "rows": rows }));
    }
    Ok(true)
}
