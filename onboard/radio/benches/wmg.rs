//! WMG timings: one incremental update (rank-one append), one removal, one full refit
//! (factorisation, and hyperparameter optimisation reported separately) at 100, 300 and 1000
//! samples, and a 100 × 100 mean + variance map.
//!
//! Run: `CARGO_TARGET_DIR=/tmp/target-rcamp cargo bench -p radio --bench wmg`

use std::hint::black_box;
use std::time::{Duration, Instant};

use radio::geom::GridSpec;
use radio::radio_model::LogDistanceAp;
use radio::wmg::{Grf, Hyper, OptimiserConfig, RadioMap, optimise};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
        "{name:<44} n={reps:<5} median {:>12.3?}  p99 {:>12.3?}",
        median, p99
    );
}

fn samples(n: usize, seed: u64) -> (Vec<[f64; 2]>, Vec<f64>) {
    let ap = LogDistanceAp {
        position: [30.0, 30.0],
        ..LogDistanceAp::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let side = (n as f64).sqrt() * 1.5; // about 1.5 m between samples, as on a survey drive
    let xs: Vec<[f64; 2]> = (0..n)
        .map(|_| [rng.random::<f64>() * side, rng.random::<f64>() * side])
        .collect();
    let ys = xs.iter().map(|p| ap.sample(*p, None, &mut rng)).collect();
    (xs, ys)
}

fn main() {
    let h = Hyper {
        mean_dbm: -70.0,
        sigma_c_db: 10.0,
        sigma_w_m: 5.0,
        sigma_n_db: 2.0,
    };
    for n in [100usize, 300, 1000] {
        let (xs, ys) = samples(n + 1, n as u64);
        let mut g = Grf::with_samples(h, &xs[..n], &ys[..n]).expect("positive definite");
        let reps = if n >= 1000 { 200 } else { 1000 };
        bench(
            &format!("update: push 1 sample at n = {n}"),
            20,
            reps,
            || {
                let t = Instant::now();
                g.push(xs[n], ys[n]).expect("positive definite");
                let e = t.elapsed();
                g.remove(n);
                e
            },
        );
        bench(
            &format!("update: remove oldest sample at n = {n}"),
            20,
            reps,
            || {
                g.push(xs[n], ys[n]).expect("positive definite");
                let t = Instant::now();
                g.remove(0);
                let e = t.elapsed();
                // Put the removed sample back at the end so n stays the same.
                g.push(xs[0], ys[0]).expect("positive definite");
                g.remove(n - 1);
                e
            },
        );
        let mut full = Grf::with_samples(h, &xs[..n], &ys[..n]).expect("positive definite");
        let reps = if n >= 1000 { 10 } else { 50 };
        bench(
            &format!("refit: factorisation from scratch at n = {n}"),
            2,
            reps,
            || {
                let t = Instant::now();
                full.refactor().expect("positive definite");
                t.elapsed()
            },
        );
        let cfg = OptimiserConfig::default();
        let mut evals = 0;
        let reps = if n >= 1000 {
            3
        } else if n >= 300 {
            5
        } else {
            20
        };
        bench(
            &format!("refit: ML optimisation (3 starts) at n = {n}"),
            1,
            reps,
            || {
                let t = Instant::now();
                let r = optimise(&xs[..n], &ys[..n], &h, &cfg).expect("optimises");
                evals = r.evaluations;
                t.elapsed()
            },
        );
        println!("{:<44} {evals} likelihood evaluations", "");
    }
    let (xs, ys) = samples(300, 7);
    let g = Grf::with_samples(h, &xs, &ys).expect("positive definite");
    let grid = GridSpec::covering([0.0, 0.0], [26.0, 26.0], 100, 100);
    bench("map: 100 x 100 mean + variance at n = 300", 1, 10, || {
        let t = Instant::now();
        black_box(RadioMap::from_field(&g, grid));
        t.elapsed()
    });
    bench("map: 100 x 100 mean only at n = 300", 2, 20, || {
        let t = Instant::now();
        black_box(grid.centers().map(|p| g.predict_mean(p)).sum::<f64>());
        t.elapsed()
    });
}
