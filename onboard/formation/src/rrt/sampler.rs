//! RANDOM_STATE of algorithm 1: uniform virtual-structure poses over the world's box, seeded.

use crate::geom::Pose;
use crate::scene::Scene;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Uniform sampler of (x, y, θ): x, y in the box around start, goal and obstacles, θ in [-π, π).
pub(crate) struct Sampler {
    rng: ChaCha8Rng,
    lo: [f64; 2],
    hi: [f64; 2],
    pub fixed_heading: Option<f64>,
}

impl Sampler {
    pub fn new(scene: &Scene, seed: u64) -> Self {
        let (lo, hi) = scene.world().bounds();
        Self { rng: ChaCha8Rng::seed_from_u64(seed), lo, hi, fixed_heading: None }
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        // A degenerate box (start = goal, no obstacles) has nothing to sample along that axis.
        if hi > lo { self.rng.random_range(lo..hi) } else { lo }
    }

    pub fn sample(&mut self) -> Pose {
        let x = self.uniform(self.lo[0], self.hi[0]);
        let y = self.uniform(self.lo[1], self.hi[1]);
        let theta = if self.fixed_heading.is_some() { 0.0 } else { self.rng.random_range(-PI..PI) };
        let theta = self.fixed_heading.unwrap_or(theta);
        Pose::new(x, y, theta)
    }
}
