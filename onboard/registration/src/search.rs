//! Neighbour search in 3-D: a k-d tree over a cloud's points.
//!
//! kiddo's immutable tree: built once per cloud (the planner never adds points), cache-friendly,
//! and it takes any number of points on one axis-aligned plane (walls and floors of a voxel
//! grid), where its mutable tree panics past its bucket size.

use std::collections::HashMap;
use std::num::NonZero;
use std::sync::OnceLock;

use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// Smallest grid cell, m; level k has cells of `BASE_CELL · 2^k`.
const BASE_CELL: f32 = 1.0 / 16.0;
/// Grid levels: cells up to 256 m; larger radii go to the k-d tree.
const LEVELS: usize = 13;

/// A multiplicative hash of a cell's three coordinates: 27 look-ups per query, where SipHash
/// (the std default, proof against adversarial keys that a point cloud cannot choose) cost
/// as much as the distance tests.
#[derive(Default, Clone, Copy)]
struct CellHasher(u64);

impl std::hash::Hasher for CellHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }

    fn write_i32(&mut self, v: i32) {
        self.write_u64(u64::from(v as u32));
    }

    fn write_u64(&mut self, v: u64) {
        // The 64-bit golden-ratio constant (Fibonacci hashing).
        self.0 = (self.0.rotate_left(21) ^ v).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }

    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

type CellMap = HashMap<[i32; 3], (u32, u32), std::hash::BuildHasherDefault<CellHasher>>;

/// Points sorted by cell, and where each cell's run starts and ends.
struct Grid {
    cell: f32,
    order: Vec<u32>,
    runs: CellMap,
}

impl Grid {
    fn key(p: &[f32; 3], cell: f32) -> [i32; 3] {
        p.map(|v| (v / cell).floor() as i32)
    }

    fn new(points: &[[f32; 3]], cell: f32) -> Self {
        let mut keyed: Vec<([i32; 3], u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| (Self::key(p, cell), i as u32))
            .collect();
        keyed.sort_unstable();
        let mut runs = CellMap::default();
        let mut start = 0;
        for i in 1..=keyed.len() {
            if i == keyed.len() || keyed[i].0 != keyed[start].0 {
                runs.insert(keyed[start].0, (start as u32, i as u32));
                start = i;
            }
        }
        Self {
            cell,
            order: keyed.into_iter().map(|k| k.1).collect(),
            runs,
        }
    }
}

/// A k-d tree and radius grids over a set of 3-D points; queries answer indices into that set.
pub struct Tree3 {
    points: Vec<[f32; 3]>,
    tree: Option<ImmutableKdTree<f32, 3>>,
    grids: [OnceLock<Grid>; LEVELS],
}

impl Tree3 {
    /// A tree over these points (an empty set answers no neighbour).
    pub fn new(points: &[[f32; 3]]) -> Self {
        let tree = (!points.is_empty()).then(|| ImmutableKdTree::new_from_slice(points));
        Self {
            points: points.to_vec(),
            tree,
            grids: std::array::from_fn(|_| OnceLock::new()),
        }
    }

    /// Indices and squared distances of the points within `radius` of `q`, in no order.
    pub fn within(&self, q: &[f32; 3], radius: f32) -> Vec<(usize, f32)> {
        let r2 = radius * radius;
        let level = (0..LEVELS).find(|&k| BASE_CELL * (1u32 << k) as f32 >= radius);
        if let (Some(level), false) = (level, self.points.is_empty()) {
            let grid = self.grids[level]
                .get_or_init(|| Grid::new(&self.points, BASE_CELL * (1u32 << level) as f32));
            let c = Grid::key(q, grid.cell);
            let mut out = Vec::new();
            // Saturating bounds: far-off points share the last cell (tested exactly), visited once.
            let span = |v: i32| v.saturating_sub(1)..=v.saturating_add(1);
            for z in span(c[2]) {
                for y in span(c[1]) {
                    for x in span(c[0]) {
                        let Some(&(a, b)) = grid.runs.get(&[x, y, z]) else {
                            continue;
                        };
                        for &i in &grid.order[a as usize..b as usize] {
                            let p = &self.points[i as usize];
                            let d2 = (p[0] - q[0]).powi(2)
                                + (p[1] - q[1]).powi(2)
                                + (p[2] - q[2]).powi(2);
                            if d2 <= r2 {
                                out.push((i as usize, d2));
                            }
                        }
                    }
                }
            }
            return out;
        }
        match &self.tree {
            Some(t) => t
                .within_unsorted::<SquaredEuclidean>(q, r2)
                .into_iter()
                .map(|n| (n.item as usize, n.distance))
                .collect(),
            None => Vec::new(),
        }
    }

    /// Index and squared distance of the point nearest `q`.
    pub fn nearest(&self, q: &[f32; 3]) -> Option<(usize, f32)> {
        self.tree.as_ref().map(|t| {
            let n = t.nearest_one::<SquaredEuclidean>(q);
            (n.item as usize, n.distance)
        })
    }

    /// Indices and squared distances of the `k` nearest points, nearest first.
    pub fn nearest_k(&self, q: &[f32; 3], k: usize) -> Vec<(usize, f32)> {
        match (&self.tree, NonZero::new(k)) {
            (Some(t), Some(k)) => t
                .nearest_n::<SquaredEuclidean>(q, k)
                .into_iter()
                .map(|n| (n.item as usize, n.distance))
                .collect(),
            _ => Vec::new(),
        }
    }
}
