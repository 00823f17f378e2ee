//! A validated world together with its obstacle index: what the CBP step and the planners read.

use crate::grid::ObstacleGrid;
use crate::state::{robot_count, robot_of};
use crate::world::World;

/// A world ready for planning.
#[derive(Debug, Clone)]
pub struct Scene {
    world: World,
    grid: ObstacleGrid,
    r_max: f64,
}

impl Scene {
    /// Validates the world and indexes its obstacles; the error says what is wrong.
    pub fn new(world: World) -> Result<Self, String> {
        world.validate()?;
        let grid = ObstacleGrid::new(&world.obstacles);
        let r_max = world.obstacles.iter().map(|o| o.r).fold(0.0, f64::max);
        Ok(Self { world, grid, r_max })
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The obstacle index.
    pub fn grid(&self) -> &ObstacleGrid {
        &self.grid
    }

    /// Largest obstacle radius, m.
    pub fn r_max(&self) -> f64 {
        self.r_max
    }

    /// The first (robot, obstacle) pair of state q that violates the clearance.
    pub fn state_collision(&self, q: &[f64]) -> Option<(usize, usize)> {
        let c = self.world.clearance;
        (0..robot_count(q.len()))
            .find_map(|i| self.grid.collides(robot_of(q, i), c).map(|k| (i, k)))
    }
}
