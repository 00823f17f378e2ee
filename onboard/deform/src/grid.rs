//! The initial shape p⁰ (annex E §III-C): a height grid over the region of interest.
//!
//! The caller builds it from the GP mean on a regular xy grid (the reference uses 0.5 cm over
//! the ROI); every node is one particle of the shape-matching simulation. The virtual object is
//! "a surface fixed to the ground from edges": the nodes on the grid's border are fixed.

use serde::{Deserialize, Serialize};

use crate::error::{DeformError, Result};

/// Heights on a regular xy grid, row-major: node `(ix, iy)` is `z[iy · nx + ix]` at
/// `origin_xy + (ix, iy) · spacing_m`. Metres, z up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeightGrid {
    /// x, y of node (0, 0), m.
    pub origin_xy: [f64; 2],
    /// Distance between neighbouring nodes, m (the reference: 0.005).
    pub spacing_m: f64,
    /// Nodes along x.
    pub nx: usize,
    /// Nodes along y.
    pub ny: usize,
    /// Heights, m, `nx · ny` of them, row-major (x fastest).
    pub z: Vec<f64>,
}

impl HeightGrid {
    /// A checked grid (see [`HeightGrid::validate`]).
    pub fn new(
        origin_xy: [f64; 2],
        spacing_m: f64,
        nx: usize,
        ny: usize,
        z: Vec<f64>,
    ) -> Result<Self> {
        let g = Self {
            origin_xy,
            spacing_m,
            nx,
            ny,
            z,
        };
        g.validate()?;
        Ok(g)
    }

    /// A checked grid with heights `f(x, y)` at the nodes.
    pub fn from_fn(
        origin_xy: [f64; 2],
        spacing_m: f64,
        nx: usize,
        ny: usize,
        f: impl Fn(f64, f64) -> f64,
    ) -> Result<Self> {
        let mut z = Vec::with_capacity(nx * ny);
        for iy in 0..ny {
            for ix in 0..nx {
                z.push(f(
                    origin_xy[0] + ix as f64 * spacing_m,
                    origin_xy[1] + iy as f64 * spacing_m,
                ));
            }
        }
        Self::new(origin_xy, spacing_m, nx, ny, z)
    }

    /// Non-empty, `z.len() == nx · ny`, finite origin and heights, positive finite spacing.
    pub fn validate(&self) -> Result<()> {
        if self.nx == 0 || self.ny == 0 || self.z.is_empty() {
            return Err(DeformError::EmptyGrid(format!(
                "{}×{} nodes, {} heights",
                self.nx,
                self.ny,
                self.z.len()
            )));
        }
        if self.z.len() != self.nx * self.ny {
            return Err(DeformError::EmptyGrid(format!(
                "{} heights for {}×{} nodes",
                self.z.len(),
                self.nx,
                self.ny
            )));
        }
        if !(self.spacing_m.is_finite() && self.spacing_m > 0.0) {
            return Err(DeformError::NonFinite(format!(
                "spacing {} m",
                self.spacing_m
            )));
        }
        if !self.origin_xy.iter().all(|v| v.is_finite()) {
            return Err(DeformError::NonFinite("origin".into()));
        }
        if let Some(i) = self.z.iter().position(|v| !v.is_finite()) {
            return Err(DeformError::NonFinite(format!("height of node {i}")));
        }
        Ok(())
    }

    /// Number of nodes (particles).
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Whether the grid has no node.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Index of node `(ix, iy)`.
    pub fn index(&self, ix: usize, iy: usize) -> usize {
        iy * self.nx + ix
    }

    /// Position of node `i`, m.
    pub fn node(&self, i: usize) -> [f64; 3] {
        let (ix, iy) = (i % self.nx, i / self.nx);
        [
            self.origin_xy[0] + ix as f64 * self.spacing_m,
            self.origin_xy[1] + iy as f64 * self.spacing_m,
            self.z[i],
        ]
    }

    /// All node positions, row-major.
    pub fn points(&self) -> Vec<[f64; 3]> {
        (0..self.len()).map(|i| self.node(i)).collect()
    }

    /// Whether node `i` is on the border (fixed to the ground).
    pub fn is_edge(&self, i: usize) -> bool {
        let (ix, iy) = (i % self.nx, i / self.nx);
        ix == 0 || iy == 0 || ix + 1 == self.nx || iy + 1 == self.ny
    }

    /// The node nearest `xy` (p_f of §III-C); `Err` if `xy` is not finite, lies outside the
    /// grid's footprint, or its nearest node is on the fixed border.
    pub fn nearest_interior_node(&self, xy: [f64; 2]) -> Result<usize> {
        let outside = DeformError::PushOutside { x: xy[0], y: xy[1] };
        if !xy.iter().all(|v| v.is_finite()) {
            return Err(outside);
        }
        let fx = (xy[0] - self.origin_xy[0]) / self.spacing_m;
        let fy = (xy[1] - self.origin_xy[1]) / self.spacing_m;
        let (mx, my) = ((self.nx - 1) as f64, (self.ny - 1) as f64);
        if !(0.0..=mx).contains(&fx) || !(0.0..=my).contains(&fy) {
            return Err(outside);
        }
        let i = self.index(fx.round() as usize, fy.round() as usize);
        if self.is_edge(i) {
            return Err(outside);
        }
        Ok(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nodes_and_edges() {
        let g = HeightGrid::from_fn([1.0, 2.0], 0.5, 4, 3, |x, y| x + y).expect("grid");
        assert_eq!(g.len(), 12);
        assert_eq!(g.node(g.index(3, 2)), [2.5, 3.0, 5.5]);
        let edges = (0..g.len()).filter(|&i| g.is_edge(i)).count();
        assert_eq!(edges, 10);
        assert_eq!(g.nearest_interior_node([1.6, 2.4]), Ok(g.index(1, 1)));
        assert!(g.nearest_interior_node([1.0, 2.0]).is_err());
        assert!(g.nearest_interior_node([0.0, 2.4]).is_err());
        assert!(g.nearest_interior_node([f64::NAN, 2.4]).is_err());
    }

    #[test]
    fn bad_grids() {
        assert!(HeightGrid::new([0.0; 2], 0.01, 0, 0, vec![]).is_err());
        assert!(HeightGrid::new([0.0; 2], 0.01, 2, 2, vec![0.0; 3]).is_err());
        assert!(HeightGrid::new([0.0; 2], 0.0, 2, 2, vec![0.0; 4]).is_err());
        assert!(HeightGrid::new([0.0; 2], 0.01, 2, 2, vec![0.0, f64::NAN, 0.0, 0.0]).is_err());
        assert!(HeightGrid::new([f64::INFINITY, 0.0], 0.01, 2, 2, vec![0.0; 4]).is_err());
    }
}
