//! Aerial-to-ground localization in the simulated district (annex G §IV, Airsim set-up): the
//! database graph from a UAV's downward camera, the query from a ground robot's forward camera
//! on a stretch of the same route; success is a position error within 30 m (annex G's t_L on
//! Airsim). Seeds 1-10 and the 7-of-10 bar were fixed before the first run.

mod common;

use xview::XView;

const SEEDS: std::ops::RangeInclusive<u64> = 1..=10;
/// annex G §IV-C: t_L = 30 m on Airsim.
const T_L_M: f64 = 30.0;
/// "A clear majority": 7 of 10.
const MIN_SUCCESSES: usize = 7;

/// (seed, error in metres or None if X-View declined, consistency score).
fn run(seed: u64) -> (u64, Option<f64>, f64, String) {
    let s = common::scenario(seed);
    let xv = XView::new(common::config()).expect("valid config");
    let db = xv.database(
        xv.build_graph(s.database.iter().map(|(f, p)| (f, p)))
            .expect("valid frames"),
    );
    let query = xv
        .build_graph(s.query.iter().map(|(f, p)| (f, p)))
        .expect("valid frames");
    let sizes = format!(
        "db {} vertices {} edges, query {} vertices {} edges",
        db.graph.vertices.len(),
        db.graph.edge_count(),
        query.vertices.len(),
        query.edge_count()
    );
    match xv.localize(&query, &db) {
        Ok(loc) => {
            let err = (loc.pose.translation.vector - s.query_truth.translation.vector).norm();
            let t = loc.timings;
            let detail = format!(
                "{sizes}; {} matches, {} inliers; desc {:?} match {:?} back-end {:?}",
                loc.matches, loc.inliers, t.descriptors, t.matching, t.back_end
            );
            (seed, Some(err), loc.consistency_m, detail)
        }
        Err(e) => (seed, None, f64::INFINITY, format!("{sizes}; {e}")),
    }
}

#[test]
fn aerial_database_ground_query_localizes_within_30_m_in_most_seeds() {
    // Two threads: the machine has two cores.
    let seeds: Vec<u64> = SEEDS.collect();
    let mut results: Vec<_> = std::thread::scope(|scope| {
        let handles: Vec<_> = seeds
            .chunks(seeds.len().div_ceil(2))
            .map(|chunk| scope.spawn(move || chunk.iter().map(|&s| run(s)).collect::<Vec<_>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a seed's run panicked"))
            .collect()
    });
    results.sort_by_key(|r| r.0);
    for (seed, err, consistency, detail) in &results {
        println!("seed {seed:2}: error {err:?} m, consistency {consistency:.2} m; {detail}");
    }
    let successes = results
        .iter()
        .filter(|r| r.1.is_some_and(|e| e <= T_L_M))
        .count();
    // Precision and recall against the consistency threshold t_c (annex G Fig. 7a).
    for t_c in [2.0, 4.0, 6.0, 8.0, 10.0, 15.0] {
        let accepted: Vec<_> = results
            .iter()
            .filter(|r| r.1.is_some() && r.2 <= t_c)
            .collect();
        let good = accepted
            .iter()
            .filter(|r| r.1.is_some_and(|e| e <= T_L_M))
            .count();
        println!(
            "t_c {t_c:4.1} m: accepted {:2}, precision {:.2}, recall {:.2}",
            accepted.len(),
            if accepted.is_empty() {
                1.0
            } else {
                good as f64 / accepted.len() as f64
            },
            good as f64 / results.len() as f64
        );
    }
    println!("success within {T_L_M} m: {successes} of {}", results.len());
    assert!(
        successes >= MIN_SUCCESSES,
        "{successes} of {} seeds localized within {T_L_M} m",
        results.len()
    );
}
