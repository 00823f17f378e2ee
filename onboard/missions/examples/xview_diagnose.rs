//! Where X-View's aerial-to-ground localization fails: for trials of an X-View mission file
//! (on seeds the caller gives, not the mission's own), per trial
//! - how many query vertices have a same-class database vertex near their true place (a
//!   partner exists), and how far the nearest one is;
//! - how many have a partner among their top-k matches (a correct candidate);
//! - how many of RANSAC's inliers are correct, and the localization error.
//!
//! Truth: a vertex's place in the world is its position carried through the true pose of the
//! frame that first saw it (the graphs' own frames drift with their odometry).
//!
//! `cargo run --release -p missions --example xview_diagnose -- MISSION.toml FIRST_SEED COUNT`

use std::path::Path;

use nalgebra::{Isometry3, Point3};
use xview::{SemanticGraph, XView, matching, walks};

/// A database vertex within this horizontal distance of a query vertex's true place, of its
/// class, is its partner (RANSAC's tolerance is 15 m).
const PARTNER_M: f64 = 10.0;

/// World positions of a graph's vertices, through the true pose of their first observation.
fn world_positions(graph: &SemanticGraph, truth: &[Isometry3<f64>]) -> Vec<Point3<f64>> {
    let mut out: Vec<Point3<f64>> = graph.vertices.iter().map(|v| v.position).collect();
    for o in graph.observations.iter().filter(|o| o.first) {
        let world_from_odom = truth[o.frame] * graph.poses[o.frame].inverse();
        out[o.vertex] = world_from_odom * graph.vertices[o.vertex].position;
    }
    out
}

fn horizontal(a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    (a - b).xy().norm()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [path, first, count] = args.as_slice() else {
        eprintln!("usage: xview_diagnose MISSION.toml FIRST_SEED COUNT");
        std::process::exit(2);
    };
    let (mission, _) = settings::load_mission(Path::new(path)).expect("mission file");
    let m = mission.xview.expect("an [xview] section");
    let first: u64 = first.parse().expect("FIRST_SEED");
    let count: u64 = count.parse().expect("COUNT");
    let mut config = missions::kinds::xview::run::estimator_config(&m).expect("estimator");
    // Trial values of the estimator's own choices, to see what they change (never the
    // simulator's).
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if let Some(t) = env("XV_TOL") {
        config.back_end.inlier_distance_m = t;
    }
    if let Some(k) = env("XV_TOPK") {
        config.matching.top_k = k as usize;
    }
    if let Some(s) = env("XV_MATCH_SIGMA") {
        config.back_end.match_sigma_m = s;
    }
    let xv = XView::new(config).expect("config");
    let classes = xv.config().blobs.classes.clone();
    println!(
        "seed  dbV  qV  partner  near_med_m  topk_ok  matches  inliers  correct  error_m  cons_m  ransac_err_m  map_err_m  map_drift_m"
    );
    let mut class_seen = vec![0usize; 256];
    let mut class_partner = vec![0usize; 256];
    let mut class_topk = vec![0usize; 256];
    for seed in first..first + count {
        let draw = missions::kinds::xview::setup::TrialDraw::draw(&m, seed);
        let sc = missions::kinds::xview::setup::scenario(&m, &draw);
        let db = xv
            .build_graph(sc.database.frames.iter().map(|(f, p)| (f, p)))
            .expect("db graph");
        let q = xv
            .build_graph(sc.query.frames.iter().map(|(f, p)| (f, p)))
            .expect("query graph");
        let dbw = world_positions(&db, &sc.database.truth);
        let qw = world_positions(&q, &sc.query.truth);
        let partner_of = |qv: usize, dv: usize| {
            db.vertices[dv].class == q.vertices[qv].class
                && horizontal(&qw[qv], &dbw[dv]) < PARTNER_M
        };
        let mut near = Vec::new();
        let mut partners = 0;
        for (i, v) in q.vertices.iter().enumerate() {
            class_seen[v.class as usize] += 1;
            let d = db
                .vertices
                .iter()
                .enumerate()
                .filter(|(_, u)| u.class == v.class)
                .map(|(j, _)| horizontal(&qw[i], &dbw[j]))
                .fold(f64::INFINITY, f64::min);
            near.push(d);
            if d < PARTNER_M {
                partners += 1;
                class_partner[v.class as usize] += 1;
            }
        }
        near.sort_by(f64::total_cmp);
        let database = xv.database(db.clone());
        let qd = walks::describe(&q, &xv.config().walks);
        let matches = matching::match_descriptors(&qd, &database.index, &xv.config().matching);
        let mut topk_ok = vec![false; q.vertices.len()];
        for mt in &matches {
            if partner_of(mt.query, mt.database) {
                topk_ok[mt.query] = true;
            }
        }
        for (i, ok) in topk_ok.iter().enumerate() {
            if *ok {
                class_topk[q.vertices[i].class as usize] += 1;
            }
        }
        let qpos: Vec<_> = q.vertices.iter().map(|v| v.position).collect();
        let dpos: Vec<_> = db.vertices.iter().map(|v| v.position).collect();
        let truth_last = sc.query.truth.last().copied().unwrap_or_default();
        let odom_last = q.poses.last().copied().unwrap_or_default();
        let (inl, correct, ransac_err) =
            match xview::backend::ransac(&qpos, &dpos, &matches, &xv.config().back_end) {
                Ok(c) => (
                    c.inliers.len(),
                    c.inliers
                        .iter()
                        .filter(|mt| partner_of(mt.query, mt.database))
                        .count(),
                    (c.database_from_query
                        .apply(&Point3::from(odom_last.translation.vector))
                        - Point3::from(truth_last.translation.vector))
                    .norm(),
                ),
                Err(_) => (0, 0, f64::NAN),
            };
        // Where the database's own (drifting) frame has the query's true last place.
        let p_true = Point3::from(truth_last.translation.vector);
        let p_map = missions::kinds::xview::run::in_database_map(&sc.database, &p_true);
        let (err, cons, map_err) = match xv.localize(&q, &database) {
            Ok(l) => (
                (l.pose.translation.vector - truth_last.translation.vector).norm(),
                l.consistency_m,
                (Point3::from(l.pose.translation.vector) - p_map).norm(),
            ),
            Err(_) => (f64::NAN, f64::NAN, f64::NAN),
        };
        println!(
            "{seed} {:4} {:3} {:8} {:11.1} {:8} {:8} {:8} {:8} {:8.1} {:7.2} {:8.1} {:8.1} {:8.1}",
            db.vertices.len(),
            q.vertices.len(),
            partners,
            near[near.len() / 2],
            topk_ok.iter().filter(|&&b| b).count(),
            matches.len(),
            inl,
            correct,
            err,
            cons,
            ransac_err,
            map_err,
            (p_map - p_true).norm()
        );
    }
    println!("class: query vertices, with a partner, with a correct top-k match");
    for (&c, name) in classes.iter().zip(&m.estimator.classes) {
        println!(
            "  {name}: {} {} {}",
            class_seen[c as usize], class_partner[c as usize], class_topk[c as usize]
        );
    }
}
