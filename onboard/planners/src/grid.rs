//! The occupancy grid: the world's obstacles rasterised and inflated by the robot's radius plus
//! a margin, so the planner can treat the robot as a point.

use settings::world::{Bounds, Circle, Obstacle};

/// A boolean occupancy grid over the world's bounds.
#[derive(Debug, Clone)]
pub struct OccupancyGrid {
    bounds: Bounds,
    resolution: f64,
    width: usize,
    height: usize,
    occupied: Vec<bool>,
    /// Distance kept from obstacle boundaries, m.
    inflation: f64,
}

impl OccupancyGrid {
    /// A grid of `bounds` at `resolution` with `obstacles` inflated by `inflation_m`.
    pub fn new(bounds: Bounds, resolution: f64, inflation_m: f64, obstacles: &[Obstacle]) -> Self {
        let width = (((bounds.max_x - bounds.min_x) / resolution).ceil() as usize).max(1);
        let height = (((bounds.max_y - bounds.min_y) / resolution).ceil() as usize).max(1);
        let mut g = Self {
            bounds,
            resolution,
            width,
            height,
            occupied: vec![false; width * height],
            inflation: inflation_m,
        };
        for o in obstacles {
            g.add(o);
        }
        g
    }

    /// Width in cells.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in cells.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Adds an obstacle (inflated).
    pub fn add(&mut self, o: &Obstacle) {
        let (min_x, min_y, max_x, max_y) = match o {
            Obstacle::Circle(c) => (c.x - c.r, c.y - c.r, c.x + c.r, c.y + c.r),
            Obstacle::Polygon(p) => p.points.iter().fold(
                (
                    f64::INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::NEG_INFINITY,
                ),
                |(a, b, c, d), q| (a.min(q[0]), b.min(q[1]), c.max(q[0]), d.max(q[1])),
            ),
        };
        let m = self.inflation + self.resolution;
        let (i0, j0) = self.cell_clamped(min_x - m, min_y - m);
        let (i1, j1) = self.cell_clamped(max_x + m, max_y + m);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let (x, y) = self.center(i, j);
                if o.signed_distance(x, y) <= self.inflation {
                    self.occupied[j * self.width + i] = true;
                }
            }
        }
    }

    /// Adds inflated circles (a map update).
    pub fn add_circles(&mut self, circles: &[Circle]) {
        for c in circles {
            self.add(&Obstacle::Circle(*c));
        }
    }

    /// The cell containing (x, y), if inside the grid.
    pub fn cell(&self, x: f64, y: f64) -> Option<(usize, usize)> {
        if !(x.is_finite() && y.is_finite()) {
            return None;
        }
        let i = ((x - self.bounds.min_x) / self.resolution).floor();
        let j = ((y - self.bounds.min_y) / self.resolution).floor();
        (i >= 0.0 && j >= 0.0 && (i as usize) < self.width && (j as usize) < self.height)
            .then_some((i as usize, j as usize))
    }

    fn cell_clamped(&self, x: f64, y: f64) -> (usize, usize) {
        let i = ((x - self.bounds.min_x) / self.resolution)
            .floor()
            .clamp(0.0, (self.width - 1) as f64);
        let j = ((y - self.bounds.min_y) / self.resolution)
            .floor()
            .clamp(0.0, (self.height - 1) as f64);
        (i as usize, j as usize)
    }

    /// The centre of cell (i, j).
    pub fn center(&self, i: usize, j: usize) -> (f64, f64) {
        (
            self.bounds.min_x + (i as f64 + 0.5) * self.resolution,
            self.bounds.min_y + (j as f64 + 0.5) * self.resolution,
        )
    }

    /// True for an occupied (or outside) cell.
    pub fn blocked(&self, i: usize, j: usize) -> bool {
        i >= self.width || j >= self.height || self.occupied[j * self.width + i]
    }

    /// True when the straight segment between two points crosses no occupied cell (sampled at a
    /// quarter cell).
    pub fn line_free(&self, a: (f64, f64), b: (f64, f64)) -> bool {
        let d = (b.0 - a.0).hypot(b.1 - a.1);
        let n = ((d / (self.resolution * 0.25)).ceil() as usize).max(1);
        (0..=n).all(|k| {
            let t = k as f64 / n as f64;
            match self.cell(a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)) {
                Some((i, j)) => !self.blocked(i, j),
                None => false,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use settings::world::Polygon;

    fn bounds() -> Bounds {
        Bounds {
            min_x: 0.0,
            min_y: 0.0,
            max_x: 10.0,
            max_y: 10.0,
        }
    }

    #[test]
    fn circle_is_inflated_by_the_margin() {
        let g = OccupancyGrid::new(
            bounds(),
            0.1,
            0.5,
            &[Obstacle::Circle(Circle {
                x: 5.0,
                y: 5.0,
                r: 1.0,
            })],
        );
        let at = |x, y| {
            let (i, j) = g.cell(x, y).expect("inside");
            g.blocked(i, j)
        };
        assert!(at(5.0, 5.0));
        assert!(at(6.4, 5.0));
        assert!(!at(6.6, 5.0));
        assert!(!g.line_free((2.0, 5.0), (8.0, 5.0)));
        assert!(g.line_free((2.0, 1.0), (8.0, 1.0)));
    }

    #[test]
    fn polygon_interior_is_blocked() {
        let sq = Polygon {
            points: vec![[2.0, 2.0], [4.0, 2.0], [4.0, 4.0], [2.0, 4.0]],
        };
        let g = OccupancyGrid::new(bounds(), 0.1, 0.2, &[Obstacle::Polygon(sq)]);
        let (i, j) = g.cell(3.0, 3.0).expect("inside");
        assert!(g.blocked(i, j));
        let (i, j) = g.cell(4.3, 3.0).expect("inside");
        assert!(!g.blocked(i, j));
    }
}
