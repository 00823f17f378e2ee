//! One X-View frame, all stages (annex G Table I): the query's 40th ground frame is extracted
//! and inserted into the graph of the 39 before it, the query graph is described, matched to the
//! aerial database and localized. Scenario seed 5 of the localization test (the largest graphs of
//! the ten: about 200 database and 36 query vertices; annex G's query graphs have 20-40).
//!
//! `cargo bench -p xview --bench frame`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::{Duration, Instant};

use xview::{StageTimings, XView};

const SEED: u64 = 5;
const WARM_UP: usize = 5;
const MEASURED: usize = 100;

fn median(mut v: Vec<Duration>) -> f64 {
    v.sort();
    v[v.len() / 2].as_secs_f64() * 1e3
}

fn min(v: &[Duration]) -> f64 {
    v.iter().min().map_or(0.0, |d| d.as_secs_f64() * 1e3)
}

fn main() {
    let s = common::scenario(SEED);
    let xv = XView::new(common::config()).expect("valid config");
    let db = xv.database(
        xv.build_graph(s.database.iter().map(|(f, p)| (f, p)))
            .expect("valid frames"),
    );
    let (last, before) = s.query.split_last().expect("query frames");
    let mut prefix = xv.graph_builder();
    for (f, p) in before {
        prefix.add_frame(f, p).expect("valid frame");
    }
    let mut stages: Vec<StageTimings> = Vec::with_capacity(MEASURED);
    let mut totals = Vec::with_capacity(MEASURED);
    let mut outcome = None;
    for i in 0..WARM_UP + MEASURED {
        let mut builder = prefix.clone();
        let start = Instant::now();
        builder
            .add_frame(black_box(&last.0), &last.1)
            .expect("valid frame");
        let loc = xv.localize(builder.graph(), &db);
        let total = start.elapsed();
        if i >= WARM_UP {
            totals.push(total);
            if let Ok(l) = &loc {
                stages.push(l.timings);
            }
        }
        outcome = Some((loc, builder.graph().vertices.len()));
    }
    // Medians: the machine is shared.
    let stage = |f: fn(&StageTimings) -> Duration| {
        let v: Vec<Duration> = stages.iter().map(f).collect();
        format!("{:8.3} ms median, {:.3} ms min", median(v.clone()), min(&v))
    };
    println!(
        "xview frame (db {} vertices, {} edges; query {} vertices):",
        db.graph.vertices.len(),
        db.graph.edge_count(),
        outcome.as_ref().map_or(0, |o| o.1)
    );
    println!("  blob extraction  {}", stage(|t| t.blob_extraction));
    println!("  graph building   {}", stage(|t| t.graph_building));
    println!("  descriptors      {}", stage(|t| t.descriptors));
    println!("  matching         {}", stage(|t| t.matching));
    println!("  back-end         {}", stage(|t| t.back_end));
    println!(
        "  total (wall)     {:8.3} ms median, {:.3} ms min, over {MEASURED} frames (annex G: 269.7 ms Airsim, 371.3 ms SYNTHIA)",
        median(totals.clone()),
        totals.iter().min().map_or(0.0, |d| d.as_secs_f64() * 1e3)
    );
    if let Some((Ok(l), _)) = &outcome {
        let err = (l.pose.translation.vector - s.query_truth.translation.vector).norm();
        println!(
            "  localized: error {err:.1} m, consistency {:.2} m, {} inliers of {} matches",
            l.consistency_m, l.inliers, l.matches
        );
    } else if let Some((Err(e), _)) = &outcome {
        println!("  not localized: {e}");
    }
}
