//! Runs the Table I experiment of annex A and prints our rows beside the reference's.
//!
//! `cargo run --release -p formation --example table1 -- [RUNS] [COUNTS] [MARGIN_M]`, e.g.
//! `-- 10 0,25,50,100,150,200,250`; the rows are also written as JSON to
//! `/tmp/formation-table1.json`.

use formation::bench::{TABLE1_COUNTS, reference_row, table1};
use formation::{Method, PlanConfig};
use std::io::Write;

fn main() {
    let mut args = std::env::args().skip(1);
    let runs: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(10);
    let counts: Vec<usize> = args
        .next()
        .map(|a| a.split(',').filter_map(|c| c.trim().parse().ok()).collect())
        .unwrap_or_else(|| TABLE1_COUNTS.to_vec());
    let margin: Option<f64> = args.next().and_then(|a| a.parse().ok());
    let cfg = PlanConfig {
        sample_margin_m: margin,
        ..PlanConfig::default()
    };
    let start = std::time::Instant::now();
    let rows = table1(&counts, runs, &cfg, |done, total| {
        eprint!(
            "\r{done}/{total} plans, {:.0} s",
            start.elapsed().as_secs_f64()
        );
        let _ = std::io::stderr().flush();
    });
    eprintln!();
    println!(
        "{:<8} {:>9} {:>10} {:>10} {:>9} {:>10} | {:>10} {:>9} {:>9}",
        "method",
        "obstacles",
        "ok/runs",
        "nodes",
        "time_s",
        "min_clr_m",
        "ref_nodes",
        "ref_time",
        "ref_ok"
    );
    let fmt = |v: Option<f64>, p: usize| v.map_or_else(|| "-".to_string(), |x| format!("{x:.p$}"));
    for r in &rows {
        let reference = reference_row(r.method, r.obstacles);
        println!(
            "{:<8} {:>9} {:>10} {:>10} {:>9} {:>10} | {:>10} {:>9} {:>9}",
            if r.method == Method::Cbp {
                "CBP-RRT"
            } else {
                "LI-RRT"
            },
            r.obstacles,
            format!("{}/{}", r.successes, r.runs),
            fmt(r.mean_nodes, 1),
            fmt(r.mean_time_s, 3),
            fmt(r.min_clearance_m, 3),
            fmt(reference.map(|x| x.nodes), 1),
            fmt(reference.map(|x| x.time_s), 2),
            reference.map_or_else(|| "-".into(), |x| format!("{}/{}", x.successes, x.runs)),
        );
    }
    match serde_json::to_string_pretty(&rows) {
        Ok(json) => {
            if let Err(e) = std::fs::write("/tmp/formation-table1.json", json) {
                eprintln!("cannot write /tmp/formation-table1.json: {e}");
            }
        }
        Err(e) => eprintln!("cannot encode rows: {e}"),
    }
    eprintln!("total {:.1} s", start.elapsed().as_secs_f64());
}
