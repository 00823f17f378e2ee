//! Bucket grid over the obstacles, so that collision checks and the CBP range rule look only at
//! the few obstacles near a robot instead of all of them.

use crate::world::Obstacle;

/// Cell edge we chose, m: about the diameter of the 0.5 m clearance disk, so a collision query
/// for one robot touches at most 2 × 2 cells.
const CELL_M: f64 = 1.0;
/// Bound on the cell count we chose, so a world spread over kilometres does not allocate a huge
/// grid; the cells grow instead.
const MAX_CELLS_MIN: usize = 4096;

/// Uniform grid of obstacle buckets (compressed rows: `starts[c]..starts[c+1]` index `items`).
#[derive(Debug, Clone)]
pub struct ObstacleGrid {
    origin: [f64; 2],
    cell: f64,
    nx: usize,
    ny: usize,
    starts: Vec<u32>,
    items: Vec<u32>,
    obstacles: Vec<Obstacle>,
}

impl ObstacleGrid {
    /// Builds the grid; each obstacle is filed in every cell its disk's bounding square touches.
    pub fn new(obstacles: &[Obstacle]) -> Self {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for o in obstacles {
            lo[0] = lo[0].min(o.x - o.r);
            lo[1] = lo[1].min(o.y - o.r);
            hi[0] = hi[0].max(o.x + o.r);
            hi[1] = hi[1].max(o.y + o.r);
        }
        if obstacles.is_empty() {
            return Self {
                origin: [0.0; 2],
                cell: CELL_M,
                nx: 0,
                ny: 0,
                starts: vec![0],
                items: Vec::new(),
                obstacles: Vec::new(),
            };
        }
        let area = (hi[0] - lo[0]).max(CELL_M) * (hi[1] - lo[1]).max(CELL_M);
        let max_cells = MAX_CELLS_MIN.max(4 * obstacles.len()) as f64;
        let cell = CELL_M.max((area / max_cells).sqrt());
        let nx = (((hi[0] - lo[0]) / cell).floor() as usize + 1).max(1);
        let ny = (((hi[1] - lo[1]) / cell).floor() as usize + 1).max(1);
        let mut grid = Self {
            origin: lo,
            cell,
            nx,
            ny,
            starts: vec![0; nx * ny + 1],
            items: Vec::new(),
            obstacles: obstacles.to_vec(),
        };
        // Two passes (count, then fill) give the compressed layout without per-cell vectors.
        for o in obstacles {
            let (x0, x1, y0, y1) = grid.span([o.x, o.y], o.r).unwrap_or((1, 0, 1, 0));
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    grid.starts[iy * nx + ix + 1] += 1;
                }
            }
        }
        for c in 0..nx * ny {
            grid.starts[c + 1] += grid.starts[c];
        }
        let mut fill = grid.starts.clone();
        grid.items = vec![0; grid.starts[nx * ny] as usize];
        for (k, o) in obstacles.iter().enumerate() {
            let (x0, x1, y0, y1) = grid.span([o.x, o.y], o.r).unwrap_or((1, 0, 1, 0));
            for iy in y0..=y1 {
                for ix in x0..=x1 {
                    let c = iy * nx + ix;
                    grid.items[fill[c] as usize] = k as u32;
                    fill[c] += 1;
                }
            }
        }
        grid
    }

    /// The obstacles, in the order of the world.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }

    /// Cell index ranges covering the square of half-side `reach` around `p`, or `None` when the
    /// square misses the grid.
    fn span(&self, p: [f64; 2], reach: f64) -> Option<(usize, usize, usize, usize)> {
        if self.nx == 0 {
            return None;
        }
        let fx0 = ((p[0] - reach - self.origin[0]) / self.cell).floor();
        let fx1 = ((p[0] + reach - self.origin[0]) / self.cell).floor();
        let fy0 = ((p[1] - reach - self.origin[1]) / self.cell).floor();
        let fy1 = ((p[1] + reach - self.origin[1]) / self.cell).floor();
        let (nx, ny) = (self.nx as f64, self.ny as f64);
        if fx1 < 0.0 || fy1 < 0.0 || fx0 >= nx || fy0 >= ny || fx0.is_nan() || fy0.is_nan() {
            return None;
        }
        let clamp = |v: f64, n: f64| v.max(0.0).min(n - 1.0) as usize;
        Some((
            clamp(fx0, nx),
            clamp(fx1, nx),
            clamp(fy0, ny),
            clamp(fy1, ny),
        ))
    }

    /// Calls `f(k)` for every obstacle `k` whose disk may come within `reach` of `p` (a superset;
    /// an obstacle spanning several cells is reported once per cell).
    pub fn for_each_near(&self, p: [f64; 2], reach: f64, mut f: impl FnMut(usize)) {
        let Some((x0, x1, y0, y1)) = self.span(p, reach) else {
            return;
        };
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                let c = iy * self.nx + ix;
                for &k in &self.items[self.starts[c] as usize..self.starts[c + 1] as usize] {
                    f(k as usize);
                }
            }
        }
    }

    /// The first obstacle whose clearance disk (radius r + `clearance`) strictly contains `p`.
    pub fn collides(&self, p: [f64; 2], clearance: f64) -> Option<usize> {
        let (x0, x1, y0, y1) = self.span(p, clearance)?;
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                let c = iy * self.nx + ix;
                for &k in &self.items[self.starts[c] as usize..self.starts[c + 1] as usize] {
                    let o = &self.obstacles[k as usize];
                    let reach = o.r + clearance;
                    let (dx, dy) = (p[0] - o.x, p[1] - o.y);
                    if dx * dx + dy * dy < reach * reach {
                        return Some(k as usize);
                    }
                }
            }
        }
        None
    }

    /// Exact distance from `p` to the nearest obstacle surface (centre distance minus r), by a
    /// scan of all obstacles; `f64::INFINITY` when there are none. Used for reports, not in loops.
    pub fn surface_distance(&self, p: [f64; 2]) -> f64 {
        self.obstacles
            .iter()
            .map(|o| (p[0] - o.x).hypot(p[1] - o.y) - o.r)
            .fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute(obs: &[Obstacle], p: [f64; 2], c: f64) -> bool {
        obs.iter().any(|o| (p[0] - o.x).hypot(p[1] - o.y) < o.r + c)
    }

    #[test]
    fn grid_collision_matches_brute_force() {
        let obs: Vec<Obstacle> = (0..60)
            .map(|k| {
                let t = f64::from(k);
                Obstacle {
                    x: (t * 1.37).sin() * 9.0,
                    y: (t * 0.71).cos() * 9.0,
                    r: (k % 4) as f64 * 0.7,
                }
            })
            .collect();
        let grid = ObstacleGrid::new(&obs);
        for i in 0..80 {
            for j in 0..80 {
                let p = [-12.0 + 0.3 * f64::from(i), -12.0 + 0.3 * f64::from(j)];
                assert_eq!(
                    grid.collides(p, 0.5).is_some(),
                    brute(&obs, p, 0.5),
                    "at {p:?}"
                );
            }
        }
    }

    #[test]
    fn empty_grid_never_collides() {
        let grid = ObstacleGrid::new(&[]);
        assert!(grid.collides([0.0, 0.0], 0.5).is_none());
        assert!(grid.surface_distance([0.0, 0.0]).is_infinite());
    }
}
