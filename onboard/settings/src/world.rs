//! The 2-D world of a mission: bounds, obstacles (circles and polygons), scripted changes.

use serde::{Deserialize, Serialize};

use crate::{Validator, finite, non_negative, positive, within};

/// An axis-aligned rectangle, m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    /// Lower x.
    pub min_x: f64,
    /// Lower y.
    pub min_y: f64,
    /// Upper x.
    pub max_x: f64,
    /// Upper y.
    pub max_y: f64,
}

impl Bounds {
    /// True when (x, y) lies inside.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (self.min_x..=self.max_x).contains(&x) && (self.min_y..=self.max_y).contains(&y)
    }

    /// Length of the diagonal, m.
    pub fn diagonal_m(&self) -> f64 {
        (self.max_x - self.min_x).hypot(self.max_y - self.min_y)
    }

    /// `Ok` when a grid of `resolution_m` cells over the bounds has at most `max` cells;
    /// otherwise the number it would have.
    pub fn grid_cells_within(&self, resolution_m: f64, max: f64) -> Result<(), f64> {
        let cells = ((self.max_x - self.min_x) / resolution_m).ceil()
            * ((self.max_y - self.min_y) / resolution_m).ceil();
        if cells.is_finite() && cells <= max {
            Ok(())
        } else {
            Err(cells)
        }
    }
}

/// The largest world coordinate, m: 100 km from the origin, far beyond any site a UGV or a team
/// of MAVs covers, and small enough that every grid and search over it stays finite.
pub const MAX_COORD_M: f64 = 1e5;

/// A circular obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Circle {
    /// Centre x, m.
    pub x: f64,
    /// Centre y, m.
    pub y: f64,
    /// Radius, m.
    pub r: f64,
}

/// A simple polygon obstacle, vertices in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Polygon {
    /// Vertices `[x, y]`, m; at least three.
    pub points: Vec<[f64; 2]>,
}

/// An obstacle of either shape.
#[derive(Debug, Clone, PartialEq)]
pub enum Obstacle {
    /// A circle.
    Circle(Circle),
    /// A polygon.
    Polygon(Polygon),
}

impl Obstacle {
    /// Distance from (x, y) to the obstacle's boundary, m; negative inside.
    pub fn signed_distance(&self, x: f64, y: f64) -> f64 {
        match self {
            Self::Circle(c) => (x - c.x).hypot(y - c.y) - c.r,
            Self::Polygon(p) => p.signed_distance(x, y),
        }
    }
}

impl Polygon {
    /// Distance from (x, y) to the boundary, m; negative inside (even-odd rule).
    pub fn signed_distance(&self, x: f64, y: f64) -> f64 {
        let n = self.points.len();
        if n == 0 {
            return f64::INFINITY;
        }
        let mut d = f64::INFINITY;
        let mut inside = false;
        for i in 0..n {
            let [ax, ay] = self.points[i];
            let [bx, by] = self.points[(i + 1) % n];
            d = d.min(segment_distance([ax, ay], [bx, by], x, y));
            if (ay > y) != (by > y) && x < ax + (y - ay) * (bx - ax) / (by - ay) {
                inside = !inside;
            }
        }
        if inside { -d } else { d }
    }
}

/// Distance from (x, y) to the segment a-b, m.
pub fn segment_distance(a: [f64; 2], b: [f64; 2], x: f64, y: f64) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((x - a[0]) * dx + (y - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (x - (a[0] + t * dx)).hypot(y - (a[1] + t * dy))
}

/// A change of the world at a scripted time (for example debris falling across a corridor),
/// reported to the planner as a map update.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldEvent {
    /// When, s from the mission start.
    pub at_s: f64,
    /// Circles that appear.
    #[serde(default)]
    pub add_circles: Vec<Circle>,
}

/// The world of a mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSpec {
    /// The area the robot may use.
    pub bounds: Bounds,
    /// Circular obstacles.
    #[serde(default)]
    pub circles: Vec<Circle>,
    /// Polygonal obstacles.
    #[serde(default)]
    pub polygons: Vec<Polygon>,
    /// Scripted changes.
    #[serde(default)]
    pub events: Vec<WorldEvent>,
}

impl WorldSpec {
    /// Every obstacle present at the start.
    pub fn initial_obstacles(&self) -> Vec<Obstacle> {
        self.circles
            .iter()
            .copied()
            .map(Obstacle::Circle)
            .chain(self.polygons.iter().cloned().map(Obstacle::Polygon))
            .collect()
    }

    pub(crate) fn validate(&self, v: &mut Validator) {
        let b = &self.bounds;
        for (k, x) in [
            ("min_x", b.min_x),
            ("min_y", b.min_y),
            ("max_x", b.max_x),
            ("max_y", b.max_y),
        ] {
            v.check(
                format!("world.bounds.{k}"),
                within(x, -MAX_COORD_M, MAX_COORD_M),
            );
        }
        if !(b.max_x > b.min_x && b.max_y > b.min_y) {
            v.check(
                "world.bounds",
                Err("max_x and max_y must exceed min_x and min_y".into()),
            );
        }
        for (i, c) in self.circles.iter().enumerate() {
            v.check(format!("world.circles[{i}].x"), finite(c.x));
            v.check(format!("world.circles[{i}].y"), finite(c.y));
            v.check(format!("world.circles[{i}].r"), positive(c.r));
        }
        for (i, p) in self.polygons.iter().enumerate() {
            if p.points.len() < 3 {
                v.check(
                    format!("world.polygons[{i}].points"),
                    Err(format!("needs at least 3 vertices, got {}", p.points.len())),
                );
            }
            for (j, q) in p.points.iter().enumerate() {
                v.check(
                    format!("world.polygons[{i}].points[{j}]"),
                    finite(q[0]).and(finite(q[1])),
                );
            }
        }
        for (i, e) in self.events.iter().enumerate() {
            v.check(format!("world.events[{i}].at_s"), non_negative(e.at_s));
            for (j, c) in e.add_circles.iter().enumerate() {
                v.check(
                    format!("world.events[{i}].add_circles[{j}].r"),
                    positive(c.r),
                );
                v.check(
                    format!("world.events[{i}].add_circles[{j}].x"),
                    finite(c.x).and(finite(c.y)),
                );
            }
        }
    }
}
