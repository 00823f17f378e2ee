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
}

impl Sampler {
    pub fn new(scene: &Scene, seed: u64, margin: Option<f64>) -> Self {
        let world = scene.world();
        let margin =
            margin.unwrap_or_else(|| world.formation.iter().map(|d| d.norm()).fold(0.0, f64::max));
        let (lo, hi) = world.bounds();
        let (lo, hi) = (
            [lo[0] - margin, lo[1] - margin],
            [hi[0] + margin, hi[1] + margin],
        );
        Self {
            rng: ChaCha8Rng::seed_from_u64(seed),
            lo,
            hi,
        }
    }

    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        // A degenerate box (start = goal, no obstacles) has nothing to sample along that axis.
        if hi > lo {
            self.rng.random_range(lo..hi)
        } else {
            lo
        }
    }

    pub fn sample(&mut self) -> Pose {
        let x = self.uniform(self.lo[0], self.hi[0]);
        let y = self.uniform(self.lo[1], self.hi[1]);
        let theta = self.rng.random_range(-PI..PI);
        Pose::new(x, y, theta)
    }
}
