//! Plane geometry shared by the modules: points in the world frame and regular grids over it.

use serde::{Deserialize, Serialize};

/// A point (x, y) in the world frame (ENU, REP-103), m.
pub type Point = [f64; 2];

/// Euclidean distance between two points, m.
pub fn dist(a: Point, b: Point) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Squared Euclidean distance between two points, m².
pub fn dist2(a: Point, b: Point) -> f64 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    dx * dx + dy * dy
}

/// Length of a polyline, m.
pub fn path_length(points: &[Point]) -> f64 {
    points.windows(2).map(|w| dist(w[0], w[1])).sum()
}

/// Points along the segment a-b no further apart than `step` m, both ends included.
pub fn sample_segment(a: Point, b: Point, step: f64) -> impl Iterator<Item = Point> {
    let len = dist(a, b);
    let n = if step > 0.0 && len.is_finite() {
        ((len / step).ceil() as usize).max(1)
    } else {
        1
    };
    (0..=n).map(move |k| {
        let s = k as f64 / n as f64;
        [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
    })
}

/// A regular grid of square cells: cell (i, j) covers
/// `[origin + i·res, origin + (i+1)·res) × [origin + j·res, origin + (j+1)·res)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Lower-left corner of cell (0, 0), m.
    pub origin_m: Point,
    /// Cell edge, m.
    pub resolution_m: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
}

impl GridSpec {
    /// Grid of `nx` × `ny` cells whose centres span `[lo, hi]` (both corners included); with one
    /// cell along an axis it sits at the middle.
    pub fn covering(lo: Point, hi: Point, nx: usize, ny: usize) -> Self {
        let nx = nx.max(1);
        let ny = ny.max(1);
        let sx = if nx > 1 {
            (hi[0] - lo[0]) / (nx - 1) as f64
        } else {
            0.0
        };
        let sy = if ny > 1 {
            (hi[1] - lo[1]) / (ny - 1) as f64
        } else {
            0.0
        };
        let res = sx.max(sy).max(f64::MIN_POSITIVE);
        // Centre the grid on the box; the shorter axis gets the same square cells.
        let cx = 0.5 * (lo[0] + hi[0]);
        let cy = 0.5 * (lo[1] + hi[1]);
        Self {
            origin_m: [cx - 0.5 * nx as f64 * res, cy - 0.5 * ny as f64 * res],
            resolution_m: res,
            nx,
            ny,
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// True when the grid has no cell.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Row-major index of cell (i, j).
    pub fn index(&self, i: usize, j: usize) -> usize {
        j * self.nx + i
    }

    /// Centre of cell (i, j), m.
    pub fn center(&self, i: usize, j: usize) -> Point {
        [
            self.origin_m[0] + (i as f64 + 0.5) * self.resolution_m,
            self.origin_m[1] + (j as f64 + 0.5) * self.resolution_m,
        ]
    }

    /// Centre of the cell with row-major index `k`, m.
    pub fn center_of_index(&self, k: usize) -> Point {
        self.center(k % self.nx, k / self.nx)
    }

    /// Cell that contains `p`, if any.
    pub fn cell_of(&self, p: Point) -> Option<(usize, usize)> {
        let fx = (p[0] - self.origin_m[0]) / self.resolution_m;
        let fy = (p[1] - self.origin_m[1]) / self.resolution_m;
        if !(fx >= 0.0 && fy >= 0.0) {
            return None;
        }
        let (i, j) = (fx.floor() as usize, fy.floor() as usize);
        (i < self.nx && j < self.ny).then_some((i, j))
    }

    /// Upper-right corner of the grid, m.
    pub fn max_corner(&self) -> Point {
        [
            self.origin_m[0] + self.nx as f64 * self.resolution_m,
            self.origin_m[1] + self.ny as f64 * self.resolution_m,
        ]
    }

    /// All cell centres in row-major order.
    pub fn centers(&self) -> impl Iterator<Item = Point> + '_ {
        (0..self.len()).map(|k| self.center_of_index(k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_of_inverts_center() {
        let g = GridSpec {
            origin_m: [-2.0, 1.0],
            resolution_m: 0.5,
            nx: 7,
            ny: 4,
        };
        for j in 0..g.ny {
            for i in 0..g.nx {
                assert_eq!(g.cell_of(g.center(i, j)), Some((i, j)));
            }
        }
        assert_eq!(g.cell_of([-2.1, 1.2]), None);
        assert_eq!(g.cell_of([f64::NAN, 1.2]), None);
        assert_eq!(g.cell_of(g.max_corner()), None);
    }

    #[test]
    fn covering_centres_span_the_box() {
        let g = GridSpec::covering([0.0, 0.0], [10.0, 5.0], 11, 6);
        let first = g.center(0, 0);
        let last = g.center(10, 5);
        assert!((first[0] - 0.0).abs() < 1e-12 && (first[1] - 0.0).abs() < 1e-12);
        assert!((last[0] - 10.0).abs() < 1e-12 && (last[1] - 5.0).abs() < 1e-12);
    }

    #[test]
    fn segment_samples_are_dense_enough() {
        let pts: Vec<Point> = sample_segment([0.0, 0.0], [1.0, 0.0], 0.3).collect();
        assert_eq!(pts.len(), 5);
        assert!(pts.windows(2).all(|w| dist(w[0], w[1]) <= 0.3 + 1e-12));
    }
}
