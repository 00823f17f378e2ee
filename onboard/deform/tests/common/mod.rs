//! Shared fixtures: flat and bumpy patches, Gaussian dents, seeded noise.
#![allow(dead_code)]

use deform::HeightGrid;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A flat patch of side `side_m` with `n`×`n` nodes, origin at (0, 0).
pub fn flat(side_m: f64, n: usize) -> HeightGrid {
    HeightGrid::from_fn([0.0, 0.0], side_m / (n - 1) as f64, n, n, |_, _| 0.0).expect("grid")
}

/// A gently curved, tilted patch (a GP mean is never exactly flat).
pub fn bumpy(side_m: f64, n: usize) -> HeightGrid {
    HeightGrid::from_fn([0.0, 0.0], side_m / (n - 1) as f64, n, n, |x, y| {
        0.02 * x - 0.01 * y + 0.003 * (20.0 * x).sin() * (15.0 * y).cos()
    })
    .expect("grid")
}

/// The points of `grid` with a Gaussian dent w(r) = d·exp(−r²/ℓ²) centred at `c`.
pub fn gaussian_dent(grid: &HeightGrid, c: [f64; 2], depth: f64, width: f64) -> Vec<[f64; 3]> {
    grid.points()
        .into_iter()
        .map(|[x, y, z]| {
            let r2 = (x - c[0]).powi(2) + (y - c[1]).powi(2);
            [x, y, z - depth * (-r2 / (width * width)).exp()]
        })
        .collect()
}

/// Adds N(0, σ²) to every z (Box-Muller), seeded.
pub fn with_z_noise(points: &[[f64; 3]], sigma: f64, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    points
        .iter()
        .map(|&[x, y, z]| {
            let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-300), rng.random());
            let g = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            [x, y, z + sigma * g]
        })
        .collect()
}
