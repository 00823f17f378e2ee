//! RCAMP timings on the scenario-1 world (annex B fig. 2): one global plan per objective, a
//! local plan, and a self-repair.
//!
//! Run: `CARGO_TARGET_DIR=/tmp/target-rcamp cargo bench -p radio --bench rcamp`

use std::hint::black_box;
use std::time::{Duration, Instant};

use radio::geom::GridSpec;
use radio::rcamp::{Objective, Rcamp, RcampConfig, RepairConfig, self_repair};
use radio::scenario::scenario1;
use radio::wmg::{Grf, Hyper, RadioMap};

/// Runs `f` `warmup` times untimed, then `reps` times timed; prints median and p99.
fn bench(name: &str, warmup: usize, reps: usize, mut f: impl FnMut() -> Duration) {
    for _ in 0..warmup {
        black_box(f());
    }
    let mut t: Vec<Duration> = (0..reps).map(|_| f()).collect();
    t.sort();
    let median = t[t.len() / 2];
    let p99 = t[((t.len() as f64 * 0.99).ceil() as usize).clamp(1, t.len()) - 1];
    println!(
        "{name:<48} n={reps:<4} median {:>12.3?}  p99 {:>12.3?}",
        median, p99
    );
}

fn main() {
    let s = scenario1(0.25).expect("valid scenario");
    let survey = s.survey(0, 2.0, 1);
    let xs: Vec<_> = survey.iter().map(|m| m.position).collect();
    let ys: Vec<_> = survey.iter().map(|m| m.rss_dbm).collect();
    let h = Hyper {
        mean_dbm: -85.0,
        sigma_c_db: 12.0,
        sigma_w_m: 4.0,
        sigma_n_db: 2.0,
    };
    let grf = Grf::with_samples(h, &xs, &ys).expect("positive definite");
    let map = RadioMap::from_field(
        &grf,
        GridSpec {
            origin_m: [0.0, 0.0],
            resolution_m: 0.5,
            nx: 80,
            ny: 80,
        },
    );
    println!(
        "scenario 1: {} survey samples, 160 x 160 terrain cells, 80 x 80 radio map",
        xs.len()
    );

    let rc = Rcamp::new(s.terrain.clone(), RcampConfig::default());
    let runs: [(&str, Objective); 3] = [
        ("plan: shortest-path baseline", Objective::ShortestPath),
        ("plan: RCAMP (eq. 12) on the radio map", Objective::Rcamp),
        (
            "plan: hierarchical RSS_min = -78 dBm",
            Objective::Hierarchical { rss_min_dbm: -78.0 },
        ),
    ];
    for (name, objective) in runs {
        let mut expansions = 0;
        bench(name, 3, 30, || {
            let t = Instant::now();
            let p = rc.plan(s.start, s.goal, &map, objective).expect("path");
            expansions = p.expansions;
            t.elapsed()
        });
        println!("{:<48} {expansions} expansions", "");
    }
    let mut expansions = 0;
    bench("plan: RCAMP querying the GRF directly", 1, 5, || {
        let t = Instant::now();
        let p = rc
            .plan(s.start, s.goal, &grf, Objective::Rcamp)
            .expect("path");
        expansions = p.expansions;
        t.elapsed()
    });
    println!("{:<48} {expansions} expansions", "");
    let global = rc
        .plan(s.start, s.goal, &map, Objective::Rcamp)
        .expect("path");
    bench("plan: local (8 m window)", 3, 50, || {
        let t = Instant::now();
        black_box(
            rc.plan_local(s.start, &global.waypoints, &map, Objective::Rcamp)
                .expect("path"),
        );
        t.elapsed()
    });
    bench(
        "self-repair from the south, then to the goal",
        2,
        20,
        || {
            let t = Instant::now();
            black_box(
                self_repair(
                    &rc,
                    [20.0, 8.0],
                    Some(s.goal),
                    Some(s.start),
                    &[],
                    &map,
                    &RepairConfig::default(),
                )
                .expect("repair"),
            );
            t.elapsed()
        },
    );
}
