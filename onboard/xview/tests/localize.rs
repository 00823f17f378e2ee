//! Aerial-to-ground localization in the simulated district (annex G §IV, Airsim set-up): the
//! database graph from a UAV's downward camera, the query from a ground robot's forward camera
//! on a stretch of the same route; success is a position error within 30 m (annex G's t_L on
//! Airsim). Seeds 1-10 and the 7-of-10 bar were fixed before the first run; the bars of the
//! noisy and the negative-control tests before theirs.

mod common;

use sim_hal::semantic::SegmentationNoise;
use xview::XView;

const SEEDS: std::ops::RangeInclusive<u64> = 1..=10;
/// annex G §IV-C: t_L = 30 m on Airsim.
const T_L_M: f64 = 30.0;
/// "A clear majority": 7 of 10.
const MIN_SUCCESSES: usize = 7;

/// (seed, error in metres or None if X-View declined, consistency score, details).
type Outcome = (u64, Option<f64>, f64, String);

fn run(seed: u64, database_seed: u64, noise: Option<SegmentationNoise>) -> Outcome {
    let s = common::scenario_with(seed, database_seed, noise);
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

/// Runs every seed on two threads (the machine has two cores), prints each and the PR table,
/// returns how many localized within t_L.
fn run_all(name: &str, database_offset: u64, noise: Option<SegmentationNoise>) -> (usize, usize) {
    let seeds: Vec<u64> = SEEDS.collect();
    let mut results: Vec<Outcome> = std::thread::scope(|scope| {
        let handles: Vec<_> = seeds
            .chunks(seeds.len().div_ceil(2))
            .map(|chunk| {
                scope.spawn(move || {
                    chunk
                        .iter()
                        .map(|&s| run(s, s + database_offset, noise))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a seed's run panicked"))
            .collect()
    });
    results.sort_by_key(|r| r.0);
    for (seed, err, consistency, detail) in &results {
        println!("{name} seed {seed:2}: error {err:?} m, consistency {consistency:.2} m; {detail}");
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
            "{name} t_c {t_c:4.1} m: accepted {:2}, precision {:.2}, recall {:.2}",
            accepted.len(),
            if accepted.is_empty() {
                1.0
            } else {
                good as f64 / accepted.len() as f64
            },
            good as f64 / results.len() as f64
        );
    }
    println!(
        "{name}: success within {T_L_M} m: {successes} of {}",
        results.len()
    );
    (successes, results.len())
}

#[test]
fn aerial_database_ground_query_localizes_within_30_m_in_most_seeds() {
    let (successes, n) = run_all("perfect", 0, None);
    assert!(
        successes >= MIN_SUCCESSES,
        "{successes} of {n} seeds localized within {T_L_M} m"
    );
}

#[test]
fn segmentation_noise_still_localizes_a_majority() {
    // Our choice of noise: 5 % of boundary pixels flip, objects under 15 pixels are missed.
    let noise = SegmentationNoise {
        boundary_flip_probability: 0.05,
        min_instance_pixels: 15,
    };
    let (successes, n) = run_all("noisy", 0, Some(noise));
    assert!(
        successes > n / 2,
        "{successes} of {n} seeds localized within {T_L_M} m"
    );
}

#[test]
fn a_database_of_another_district_does_not_localize() {
    // Negative control: the query's district is not the database's, so a localization within
    // 30 m of the truth is chance or a leak of the truth into the query. Chance is not small:
    // every district is a street grid over about the same 300 m square starting at the origin,
    // and both the estimate and the truth lie on streets (the first run: 2 of 10).
    let (successes, n) = run_all("other district", 100, None);
    assert!(
        successes <= 2,
        "{successes} of {n} seeds 'localized' in the wrong district"
    );
}
