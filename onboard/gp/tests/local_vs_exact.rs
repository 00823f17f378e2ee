//! The local GP's error against the exact GP on a smooth synthetic 2.5-D terrain of 1 500
//! points, small enough for the exact GP.

use gp::{ExactGp, LocalGp, SeKernel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn terrain(x: f64, y: f64) -> f64 {
    0.03 * (std::f64::consts::TAU * x / 0.35).sin() * (std::f64::consts::TAU * y / 0.3).cos()
        + 0.01 * x
}

#[test]
fn local_matches_exact_on_smooth_terrain() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let points: Vec<[f64; 2]> = (0..1500)
        .map(|_| [rng.random_range(0.0..0.7), rng.random_range(0.0..0.6)])
        .collect();
    let values: Vec<f64> = points
        .iter()
        .map(|p| terrain(p[0], p[1]) + 0.001 * (rng.random::<f64>() - 0.5) * 2.0)
        .collect();
    let kernel = SeKernel {
        sigma_c: 0.03,
        length_m: 0.06,
        noise: 0.001,
    };
    let mean = gp::fit::median(&values);
    let exact = ExactGp::new(&points, &values, mean, kernel).expect("exact");
    let local = LocalGp::new(&points, &values, mean, kernel, 32).expect("local");
    let queries: Vec<[f64; 2]> = (0..300)
        .map(|_| [rng.random_range(0.02..0.68), rng.random_range(0.02..0.58)])
        .collect();
    let (e, l) = (exact.predict_many(&queries), local.predict_many(&queries));
    let n = queries.len() as f64;
    let mean_err = e
        .iter()
        .zip(&l)
        .map(|(a, b)| (a.mean - b.mean).abs())
        .sum::<f64>()
        / n;
    let max_err = e
        .iter()
        .zip(&l)
        .map(|(a, b)| (a.mean - b.mean).abs())
        .fold(0.0, f64::max);
    let sd = |v: f64| v.max(0.0).sqrt();
    let sd_err = e
        .iter()
        .zip(&l)
        .map(|(a, b)| (sd(a.var) - sd(b.var)).abs())
        .sum::<f64>()
        / n;
    let mean_sd = e.iter().map(|a| sd(a.var)).sum::<f64>() / n;
    println!(
        "mean |Δmean| {mean_err:.2e} m, max {max_err:.2e} m, mean |Δsd| {sd_err:.2e} m of mean sd {mean_sd:.2e} m"
    );
    assert!(mean_err < 1e-3, "mean error {mean_err} m");
    assert!(max_err < 5e-3, "max error {max_err} m");
    // Fewer conditioning points never lower the variance; the gap stays a fraction of the sd.
    assert!(e.iter().zip(&l).all(|(a, b)| b.var >= a.var - 1e-9));
    assert!(sd_err < 0.5 * mean_sd, "sd error {sd_err} of {mean_sd}");
    // Both GPs also fit the terrain itself.
    let truth_err = queries
        .iter()
        .zip(&l)
        .map(|(q, p)| (p.mean - terrain(q[0], q[1])).abs())
        .sum::<f64>()
        / n;
    assert!(truth_err < 2e-3, "error against the terrain {truth_err} m");
}
