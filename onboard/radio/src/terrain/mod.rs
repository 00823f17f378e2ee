//! 2.5-D traversability grid: classes, heights, roughness and clearance, and the traversability
//! cost that stands in for annex B eq. 10.
//!
//! trav(p) = w_L(p) · (1 + w_Cl(p) + w_Dn(p) + w_Rg(p))        // annex B eq. 10, with our "1 +"
//!
//! w_L is the class weight, w_Cl grows from 0 at the safe clearance to `weights.clearance` at the
//! robot radius, w_Dn is roughness over a reference, and w_Rg (undefined in the text) is the
//! slope over the steepest traversable slope. The base term 1 is ours, so that the class weight
//! also acts on clean open ground. The traversable map M_t keeps the cells that are not
//! obstacles, have clearance ≥ the robot radius and are within the slope and roughness limits.

mod clearance;
mod spec;

use std::cmp::Reverse;
use std::collections::BinaryHeap;

pub use spec::{CellClass, CostWeights, MAX_CELLS, Primitive, RobotSpec, Surface, TerrainSpec};

use crate::geom::{GridSpec, Point, dist2, sample_segment};

/// Why a terrain could not be built or changed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TerrainError {
    /// The JSON text did not parse.
    #[error("terrain spec: {0}")]
    Parse(String),
    /// A value is out of range.
    #[error("terrain spec: `{field}` {reason}")]
    Invalid {
        /// The offending key.
        field: String,
        /// Why.
        reason: String,
    },
}

/// The traversability grid.
#[derive(Debug, Clone)]
pub struct Terrain {
    grid: GridSpec,
    robot: RobotSpec,
    weights: CostWeights,
    class: Vec<CellClass>,
    height: Vec<f64>,
    roughness: Vec<f64>,
    clearance: Vec<f64>,
    trav: Vec<f64>,
    trav_range: (f64, f64),
    version: u64,
}

impl Terrain {
    /// Builds the grid from a spec.
    pub fn from_spec(spec: &TerrainSpec) -> Result<Self, TerrainError> {
        spec.validate()
            .map_err(|(field, reason)| TerrainError::Invalid { field, reason })?;
        let nx = ((spec.size_m[0] / spec.resolution_m).ceil() as usize).max(1);
        let ny = ((spec.size_m[1] / spec.resolution_m).ceil() as usize).max(1);
        let grid = GridSpec {
            origin_m: spec.origin_m,
            resolution_m: spec.resolution_m,
            nx,
            ny,
        };
        let n = grid.len();
        let mut t = Self {
            grid,
            robot: spec.robot,
            weights: spec.weights,
            class: vec![spec.base.class; n],
            height: vec![spec.base.height_m; n],
            roughness: vec![spec.base.roughness_m; n],
            clearance: Vec::new(),
            trav: Vec::new(),
            trav_range: (1.0, 1.0),
            version: 0,
        };
        for p in &spec.primitives {
            t.paint(p);
        }
        t.derive();
        Ok(t)
    }

    /// Parses a JSON [`TerrainSpec`] (unknown keys rejected) and builds the grid.
    pub fn from_json(text: &str) -> Result<Self, TerrainError> {
        let spec: TerrainSpec =
            serde_json::from_str(text).map_err(|e| TerrainError::Parse(e.to_string()))?;
        Self::from_spec(&spec)
    }

    /// Paints one more primitive (a map update) and recomputes clearance and costs.
    pub fn apply(&mut self, primitive: &Primitive) -> Result<(), TerrainError> {
        primitive
            .validate()
            .map_err(|reason| TerrainError::Invalid {
                field: "primitive".into(),
                reason,
            })?;
        self.paint(primitive);
        self.derive();
        self.version += 1;
        Ok(())
    }

    fn paint(&mut self, p: &Primitive) {
        let g = self.grid;
        for k in 0..g.len() {
            let c = g.center_of_index(k);
            let (inside, class, h, r) = match p {
                Primitive::Rect {
                    min_m,
                    max_m,
                    class,
                    height_m,
                    roughness_m,
                } => (
                    c[0] >= min_m[0] && c[0] <= max_m[0] && c[1] >= min_m[1] && c[1] <= max_m[1],
                    *class,
                    *height_m,
                    *roughness_m,
                ),
                Primitive::Circle {
                    center_m,
                    radius_m,
                    class,
                    height_m,
                    roughness_m,
                } => (
                    dist2(c, *center_m) <= radius_m * radius_m,
                    *class,
                    *height_m,
                    *roughness_m,
                ),
                Primitive::Wall {
                    from_m,
                    to_m,
                    thickness_m,
                } => {
                    // Half a cell diagonal at least, so a thin wall is never skipped.
                    let half =
                        (0.5 * thickness_m).max(g.resolution_m * std::f64::consts::FRAC_1_SQRT_2);
                    (
                        segment_dist2(c, *from_m, *to_m) <= half * half,
                        CellClass::Obstacle,
                        None,
                        None,
                    )
                }
            };
            if inside {
                self.class[k] = class;
                if let Some(h) = h {
                    self.height[k] = h;
                }
                if let Some(r) = r {
                    self.roughness[k] = r;
                }
            }
        }
    }

    /// Recomputes clearance, slope and trav for every cell.
    fn derive(&mut self) {
        let g = self.grid;
        let obstacle: Vec<bool> = self
            .class
            .iter()
            .map(|c| *c == CellClass::Obstacle)
            .collect();
        let half = 0.5 * g.resolution_m;
        self.clearance = clearance::distance_transform(&obstacle, g.nx, g.ny)
            .into_iter()
            .map(|d| (d * g.resolution_m - half).max(0.0))
            .collect();
        let (r, w) = (self.robot, self.weights);
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        self.trav = (0..g.len())
            .map(|k| {
                let class_w = match self.class[k] {
                    CellClass::Flat => w.flat,
                    CellClass::Grass => w.grass,
                    CellClass::Rubble => w.rubble,
                    CellClass::Obstacle => return f64::INFINITY,
                };
                let clear = self.clearance[k];
                let slope = self.slope(k);
                if clear < r.radius_m
                    || slope > r.max_slope
                    || self.roughness[k] > r.max_roughness_m
                {
                    return f64::INFINITY;
                }
                let w_cl = w.clearance
                    * ((r.safe_clearance_m - clear) / (r.safe_clearance_m - r.radius_m))
                        .clamp(0.0, 1.0);
                let w_dn = w.roughness * self.roughness[k] / w.roughness_ref_m;
                let w_rg = w.slope * slope / r.max_slope;
                let v = class_w * (1.0 + w_cl + w_dn + w_rg); // annex B eq. 10
                lo = lo.min(v);
                hi = hi.max(v);
                v
            })
            .collect();
        self.trav_range = if lo <= hi { (lo, hi) } else { (1.0, 1.0) };
    }

    /// |∇h| at cell k by central differences (one-sided at the border).
    fn slope(&self, k: usize) -> f64 {
        let g = &self.grid;
        let (i, j) = (k % g.nx, k / g.nx);
        let h = |i: usize, j: usize| self.height[g.index(i, j)];
        let d = |a: usize, b: usize| (b - a).max(1) as f64 * g.resolution_m;
        let (il, ir) = (i.saturating_sub(1), (i + 1).min(g.nx - 1));
        let (jl, jr) = (j.saturating_sub(1), (j + 1).min(g.ny - 1));
        let gx = (h(ir, j) - h(il, j)) / d(il, ir);
        let gy = (h(i, jr) - h(i, jl)) / d(jl, jr);
        gx.hypot(gy)
    }

    /// The grid.
    pub fn grid(&self) -> &GridSpec {
        &self.grid
    }

    /// The robot model.
    pub fn robot(&self) -> &RobotSpec {
        &self.robot
    }

    /// Incremented by every [`Terrain::apply`].
    pub fn version(&self) -> u64 {
        self.version
    }

    /// Class at `p`, None outside the map.
    pub fn class_at(&self, p: Point) -> Option<CellClass> {
        self.grid
            .cell_of(p)
            .map(|(i, j)| self.class[self.grid.index(i, j)])
    }

    /// True where `p` is an obstacle cell (outside the map is not an obstacle).
    pub fn is_obstacle(&self, p: Point) -> bool {
        self.class_at(p) == Some(CellClass::Obstacle)
    }

    /// Obstacle clearance δ at `p`, m (0 outside the map).
    pub fn clearance(&self, p: Point) -> f64 {
        self.grid
            .cell_of(p)
            .map_or(0.0, |(i, j)| self.clearance[self.grid.index(i, j)])
    }

    /// trav(p) of eq. 10, or None where `p` is not in the traversable map M_t.
    pub fn trav(&self, p: Point) -> Option<f64> {
        let (i, j) = self.grid.cell_of(p)?;
        let v = self.trav[self.grid.index(i, j)];
        v.is_finite().then_some(v)
    }

    /// trav of the cell with row-major index `k` (∞ when not traversable).
    pub fn cell_trav(&self, k: usize) -> f64 {
        self.trav.get(k).copied().unwrap_or(f64::INFINITY)
    }

    /// True where `p` is in the traversable map M_t.
    pub fn is_traversable(&self, p: Point) -> bool {
        self.trav(p).is_some()
    }

    /// (trav_min, trav_max) over M_t, the normalisation of π1 (eq. 12).
    pub fn trav_range(&self) -> (f64, f64) {
        self.trav_range
    }

    /// True when every point of the segment a-b (checked every half cell) is traversable.
    pub fn segment_free(&self, a: Point, b: Point) -> bool {
        sample_segment(a, b, 0.5 * self.grid.resolution_m).all(|q| self.is_traversable(q))
    }

    /// The traversable cell centre nearest to `p` within `radius` m, if any.
    pub fn nearest_traversable(&self, p: Point, radius: f64) -> Option<Point> {
        let g = &self.grid;
        let reach = (radius / g.resolution_m).ceil() as isize + 1;
        let (ci, cj) = (
            ((p[0] - g.origin_m[0]) / g.resolution_m).floor() as isize,
            ((p[1] - g.origin_m[1]) / g.resolution_m).floor() as isize,
        );
        let mut best: Option<(f64, Point)> = None;
        for j in (cj - reach).max(0)..=(cj + reach).min(g.ny as isize - 1) {
            for i in (ci - reach).max(0)..=(ci + reach).min(g.nx as isize - 1) {
                let k = g.index(i as usize, j as usize);
                let c = g.center_of_index(k);
                let d2 = dist2(c, p);
                if self.trav[k].is_finite()
                    && d2 <= radius * radius
                    && best.is_none_or(|(b, _)| d2 < b)
                {
                    best = Some((d2, c));
                }
            }
        }
        best.map(|(_, c)| c)
    }

    /// Shortest 8-connected path length through M_t from `p` to every cell centre, m (∞ where
    /// unreachable; all ∞ when `p` is not traversable).
    pub fn geodesic_from(&self, p: Point) -> Vec<f64> {
        let g = self.grid;
        let mut d = vec![f64::INFINITY; g.len()];
        let Some((si, sj)) = g.cell_of(p) else {
            return d;
        };
        let start = g.index(si, sj);
        if !self.trav[start].is_finite() {
            return d;
        }
        d[start] = 0.0;
        let mut heap = BinaryHeap::new();
        heap.push(Reverse((Ordered(0.0), start)));
        let diag = g.resolution_m * std::f64::consts::SQRT_2;
        while let Some(Reverse((Ordered(dk), k))) = heap.pop() {
            if dk > d[k] {
                continue;
            }
            let (i, j) = ((k % g.nx) as isize, (k / g.nx) as isize);
            for (di, dj) in [
                (-1, 0),
                (1, 0),
                (0, -1),
                (0, 1),
                (-1, -1),
                (-1, 1),
                (1, -1),
                (1, 1),
            ] {
                let (ni, nj) = (i + di, j + dj);
                if ni < 0 || nj < 0 || ni >= g.nx as isize || nj >= g.ny as isize {
                    continue;
                }
                let nk = g.index(ni as usize, nj as usize);
                if !self.trav[nk].is_finite() {
                    continue;
                }
                // No corner cutting past a blocked cell.
                if di != 0
                    && dj != 0
                    && (!self.trav[g.index(ni as usize, j as usize)].is_finite()
                        || !self.trav[g.index(i as usize, nj as usize)].is_finite())
                {
                    continue;
                }
                let nd = dk
                    + if di != 0 && dj != 0 {
                        diag
                    } else {
                        g.resolution_m
                    };
                if nd < d[nk] {
                    d[nk] = nd;
                    heap.push(Reverse((Ordered(nd), nk)));
                }
            }
        }
        d
    }
}

/// Squared distance from `p` to the segment a-b.
fn segment_dist2(p: Point, a: Point, b: Point) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let s = if len2 > 0.0 {
        (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist2(p, [a[0] + s * ab[0], a[1] + s * ab[1]])
}

/// f64 with a total order, for priority queues.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Ordered(pub f64);

impl Eq for Ordered {}

impl PartialOrd for Ordered {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Ordered {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

#[cfg(test)]
mod tests;
