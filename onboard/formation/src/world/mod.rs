//! Worlds the formation plans in: obstacles, start, goal, formation offsets and clearance; read
//! from JSON files or generated at random as in annex A §IV.

mod json;
mod random;

pub use json::WorldError;
pub use random::{RandomWorldSpec, random_world};

use crate::geom::{Point, Pose};
use crate::state::slot;
use serde::{Deserialize, Serialize};

/// A circular obstacle (annex A eq. 16: centre p_obs-k, radius r_k; r = 0 is a point).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Centre x, m.
    pub x: f64,
    /// Centre y, m.
    pub y: f64,
    /// Radius, m.
    pub r: f64,
}

/// A planning problem: the formation must go from `start` to `goal` keeping `clearance` from
/// every obstacle surface with every robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    /// Obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Start pose of the virtual structure.
    pub start: Pose,
    /// Goal pose of the virtual structure.
    pub goal: Pose,
    /// Formation offsets d_i of the robots relative to the virtual structure, m.
    pub formation: Vec<Point>,
    /// Least distance every robot keeps from every obstacle surface, m.
    pub clearance: f64,
}

/// The largest coordinate and offset, m: 100 km, far beyond any site a team covers; beyond it
/// the sampling box makes the search practically endless.
pub const MAX_COORD_M: f64 = 1e5;

/// `Err` naming `what` when a coordinate lies beyond [`MAX_COORD_M`].
fn within_extent(what: &str, coords: &[f64]) -> Result<(), String> {
    match coords.iter().find(|c| c.abs() > MAX_COORD_M) {
        Some(c) => Err(format!(
            "{what}: coordinate {c:e} m lies beyond {MAX_COORD_M:e} m from the origin"
        )),
        None => Ok(()),
    }
}

impl World {
    /// Checks the values: finite numbers within [`MAX_COORD_M`], clearance ≥ 0, r ≥ 0, at least
    /// one robot, and start and goal free of collision. The error says what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        if !self.clearance.is_finite() || self.clearance < 0.0 {
            return Err(format!(
                "clearance must be finite and >= 0, got {}",
                self.clearance
            ));
        }
        if self.formation.is_empty() {
            return Err("formation must hold at least one robot".into());
        }
        for (i, d) in self.formation.iter().enumerate() {
            if !(d.x.is_finite() && d.y.is_finite()) {
                return Err(format!("formation[{i}] is not finite: ({}, {})", d.x, d.y));
            }
            within_extent(&format!("formation[{i}]"), &[d.x, d.y])?;
        }
        for (k, o) in self.obstacles.iter().enumerate() {
            if !(o.x.is_finite() && o.y.is_finite()) {
                return Err(format!(
                    "obstacles[{k}] centre is not finite: ({}, {})",
                    o.x, o.y
                ));
            }
            within_extent(&format!("obstacles[{k}]"), &[o.x, o.y, o.r])?;
            if !o.r.is_finite() || o.r < 0.0 {
                return Err(format!(
                    "obstacles[{k}].r must be finite and >= 0, got {}",
                    o.r
                ));
            }
        }
        for (name, pose) in [("start", &self.start), ("goal", &self.goal)] {
            if !pose.is_finite() {
                return Err(format!("{name} is not finite: {pose:?}"));
            }
            within_extent(name, &[pose.x, pose.y])?;
            if let Some((i, k, d)) = self.collision_at(pose) {
                let o = &self.obstacles[k];
                return Err(format!(
                    "{name} is in collision: robot {i} is {d:.3} m from the centre of obstacles[{k}] \
                     at ({}, {}), less than r + clearance = {:.3} m",
                    o.x,
                    o.y,
                    o.r + self.clearance
                ));
            }
        }
        Ok(())
    }

    /// The first (robot, obstacle, centre distance) that violates the clearance when the formation
    /// stands exactly at `pose`.
    pub fn collision_at(&self, pose: &Pose) -> Option<(usize, usize, f64)> {
        for (i, d) in self.formation.iter().enumerate() {
            let p = slot(pose, d);
            for (k, o) in self.obstacles.iter().enumerate() {
                let dist = (p[0] - o.x).hypot(p[1] - o.y);
                if dist < o.r + self.clearance {
                    return Some((i, k, dist));
                }
            }
        }
        None
    }

    /// Sampling bounds for the virtual structure: the box around start, goal and the obstacle
    /// centres, as ([x_min, y_min], [x_max, y_max]).
    pub fn bounds(&self) -> ([f64; 2], [f64; 2]) {
        let mut lo = [self.start.x.min(self.goal.x), self.start.y.min(self.goal.y)];
        let mut hi = [self.start.x.max(self.goal.x), self.start.y.max(self.goal.y)];
        for o in &self.obstacles {
            lo = [lo[0].min(o.x), lo[1].min(o.y)];
            hi = [hi[0].max(o.x), hi[1].max(o.y)];
        }
        (lo, hi)
    }

    /// The annex A §IV formation: one robot at the virtual-structure origin and four at (±1, ±1) m.
    pub fn paper_formation() -> Vec<Point> {
        vec![
            Point::new(0.0, 0.0),
            Point::new(1.0, 1.0),
            Point::new(-1.0, 1.0),
            Point::new(-1.0, -1.0),
            Point::new(1.0, -1.0),
        ]
    }
}
