//! Random worlds of annex A §IV: point obstacles uniform in a square, kept away from start and
//! goal, reproducible from a seed.

use super::{Obstacle, World};
use crate::geom::Pose;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What a random world looks like; the defaults are annex A §IV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomWorldSpec {
    /// Number of obstacles.
    pub obstacles: usize,
    /// Obstacles are uniform in (-half_size, -half_size)..(half_size, half_size), m.
    pub half_size: f64,
    /// No obstacle centre within this distance of the start or goal position, m.
    pub keep_out: f64,
    /// Obstacle radius, m (0: point obstacles).
    pub radius: f64,
    /// Clearance every robot keeps, m.
    pub clearance: f64,
}

impl Default for RandomWorldSpec {
    fn default() -> Self {
        // annex A §IV and Fig. 1: 20 m square, start (-10,-10), goal (10,10), clearance 0.5 m;
        // the 2.5 m keep-out is this project's brief.
        Self {
            obstacles: 0,
            half_size: 10.0,
            keep_out: 2.5,
            radius: 0.0,
            clearance: 0.5,
        }
    }
}

/// Rejection tries per obstacle we allow before giving up, so an impossible spec (a keep-out
/// that covers the square) ends with an error instead of looping.
const TRIES_PER_OBSTACLE: usize = 10_000;

impl RandomWorldSpec {
    /// Generates the world for `seed` (ChaCha8, so the same seed gives the same world on every
    /// machine); the error says why the spec cannot give a valid world.
    pub fn generate(&self, seed: u64) -> Result<World, String> {
        let h = self.half_size;
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("half_size must be finite and > 0, got {h}"));
        }
        let start = Pose::new(-h, -h, 0.0);
        let goal = Pose::new(h, h, 0.0);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut obstacles = Vec::with_capacity(self.obstacles);
        let keep2 = self.keep_out * self.keep_out;
        let mut tries = 0usize;
        while obstacles.len() < self.obstacles {
            tries += 1;
            if tries > TRIES_PER_OBSTACLE * self.obstacles {
                return Err(format!(
                    "could not place {} obstacles outside the keep-out",
                    self.obstacles
                ));
            }
            let x = rng.random_range(-h..h);
            let y = rng.random_range(-h..h);
            let near = |p: &Pose| (x - p.x).powi(2) + (y - p.y).powi(2) < keep2;
            if near(&start) || near(&goal) {
                continue;
            }
            obstacles.push(Obstacle {
                x,
                y,
                r: self.radius,
            });
        }
        let world = World {
            obstacles,
            start,
            goal,
            formation: World::paper_formation(),
            clearance: self.clearance,
        };
        world.validate()?;
        Ok(world)
    }
}

/// The annex A §IV world with `obstacles` point obstacles for `seed`.
pub fn random_world(obstacles: usize, seed: u64) -> Result<World, String> {
    RandomWorldSpec {
        obstacles,
        ..RandomWorldSpec::default()
    }
    .generate(seed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_world_and_keep_out_holds() {
        let a = random_world(250, 7).expect("world");
        let b = random_world(250, 7).expect("world");
        let c = random_world(250, 8).expect("world");
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(a.obstacles.len(), 250);
        for o in &a.obstacles {
            assert!(o.x.abs() <= 10.0 && o.y.abs() <= 10.0 && o.r == 0.0);
            for p in [&a.start, &a.goal] {
                assert!((o.x - p.x).hypot(o.y - p.y) >= 2.5);
            }
        }
        assert!(a.validate().is_ok());
    }

    #[test]
    fn impossible_spec_is_an_error() {
        let spec = RandomWorldSpec {
            obstacles: 3,
            keep_out: 100.0,
            ..RandomWorldSpec::default()
        };
        assert!(spec.generate(1).is_err());
    }
}
