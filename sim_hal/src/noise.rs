//! Seeded Gaussian noise for the simulated sensors.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A seeded normal(0, 1) source (Box-Muller on ChaCha8, reproducible on every platform).
pub(crate) struct Gaussian {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl Gaussian {
    pub(crate) fn new(seed: u64) -> Self {
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            spare: None,
        }
    }

    pub(crate) fn sample(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        // u1 in (0, 1] so that ln(u1) is finite.
        let u1: f64 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moments_are_standard_normal() {
        let mut g = Gaussian::new(3);
        let n = 100_000;
        let xs: Vec<f64> = (0..n).map(|_| g.sample()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.02, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "var {var}");
    }

    #[test]
    fn same_seed_same_sequence() {
        let a: Vec<f64> = {
            let mut g = Gaussian::new(9);
            (0..10).map(|_| g.sample()).collect()
        };
        let b: Vec<f64> = {
            let mut g = Gaussian::new(9);
            (0..10).map(|_| g.sample()).collect()
        };
        assert_eq!(a, b);
    }
}
