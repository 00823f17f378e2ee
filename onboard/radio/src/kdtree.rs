//! Insert-only 2-D kd-tree over the visited nodes of the randomized A* (annex B §III-C.3).
//!
//! Nodes are inserted in the random order the search produces them, which keeps the expected
//! depth logarithmic without rebalancing; the search never deletes.

use crate::geom::{Point, dist2};

#[derive(Debug, Clone)]
struct Node {
    p: Point,
    item: usize,
    left: Option<usize>,
    right: Option<usize>,
}

/// A 2-D kd-tree mapping points to item indices.
#[derive(Debug, Clone, Default)]
pub struct KdTree {
    nodes: Vec<Node>,
}

impl KdTree {
    /// An empty tree.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of stored points.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Stores `p` with the index `item`. Non-finite points are ignored.
    pub fn insert(&mut self, p: Point, item: usize) {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return;
        }
        let new = self.nodes.len();
        self.nodes.push(Node {
            p,
            item,
            left: None,
            right: None,
        });
        if new == 0 {
            return;
        }
        let mut cur = 0;
        let mut axis = 0;
        loop {
            let go_left = p[axis] < self.nodes[cur].p[axis];
            let slot = if go_left {
                self.nodes[cur].left
            } else {
                self.nodes[cur].right
            };
            match slot {
                Some(next) => cur = next,
                None => {
                    if go_left {
                        self.nodes[cur].left = Some(new);
                    } else {
                        self.nodes[cur].right = Some(new);
                    }
                    return;
                }
            }
            axis ^= 1;
        }
    }

    /// The stored item nearest to `p` and its squared distance, m².
    pub fn nearest(&self, p: Point) -> Option<(usize, f64)> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best = (usize::MAX, f64::INFINITY);
        // Explicit stack of (node, axis, squared distance to its splitting plane): the tree is
        // not rebalanced, so recursion depth is not bounded by log n.
        let mut stack = vec![(0usize, 0usize, 0.0f64)];
        while let Some((at, axis, plane2)) = stack.pop() {
            if plane2 >= best.1 {
                continue;
            }
            let node = &self.nodes[at];
            let d2 = dist2(node.p, p);
            if d2 < best.1 {
                best = (node.item, d2);
            }
            let diff = p[axis] - node.p[axis];
            let (near, far) = if diff < 0.0 {
                (node.left, node.right)
            } else {
                (node.right, node.left)
            };
            if let Some(f) = far {
                stack.push((f, axis ^ 1, diff * diff));
            }
            if let Some(n) = near {
                stack.push((n, axis ^ 1, 0.0));
            }
        }
        Some(best)
    }

    /// True when some stored point lies within `radius` m of `p`.
    pub fn any_within(&self, p: Point, radius: f64) -> bool {
        self.nearest(p).is_some_and(|(_, d2)| d2 <= radius * radius)
    }

    /// Items of all stored points within `radius` m of `p`, in no particular order.
    pub fn within(&self, p: Point, radius: f64) -> Vec<usize> {
        let mut out = Vec::new();
        let mut stack = if self.nodes.is_empty() {
            vec![]
        } else {
            vec![(0usize, 0usize)]
        };
        while let Some((at, axis)) = stack.pop() {
            let node = &self.nodes[at];
            if dist2(node.p, p) <= radius * radius {
                out.push(node.item);
            }
            let diff = p[axis] - node.p[axis];
            if let Some(l) = node.left
                && diff - radius < 0.0
            {
                stack.push((l, axis ^ 1));
            }
            if let Some(r) = node.right
                && diff + radius >= 0.0
            {
                stack.push((r, axis ^ 1));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn matches_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let pts: Vec<Point> = (0..500)
            .map(|_| [rng.random::<f64>() * 50.0, rng.random::<f64>() * 20.0])
            .collect();
        let mut tree = KdTree::new();
        for (i, p) in pts.iter().enumerate() {
            tree.insert(*p, i);
        }
        for _ in 0..200 {
            let q = [
                rng.random::<f64>() * 60.0 - 5.0,
                rng.random::<f64>() * 30.0 - 5.0,
            ];
            let (bi, bd) = tree.nearest(q).expect("tree is not empty");
            let brute = pts
                .iter()
                .map(|p| dist2(*p, q))
                .fold(f64::INFINITY, f64::min);
            assert!((bd - brute).abs() < 1e-12, "{bd} vs {brute}");
            assert!((dist2(pts[bi], q) - brute).abs() < 1e-12);
            let mut got = tree.within(q, 3.0);
            got.sort_unstable();
            let want: Vec<usize> = (0..pts.len())
                .filter(|&i| dist2(pts[i], q) <= 9.0)
                .collect();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn a_degenerate_line_of_points_does_not_overflow_the_stack() {
        let mut tree = KdTree::new();
        for i in 0..30_000 {
            tree.insert([i as f64, i as f64], i);
        }
        assert_eq!(
            tree.nearest([15_000.2, 15_000.0]).map(|(i, _)| i),
            Some(15_000)
        );
        assert_eq!(tree.within([10.0, 10.0], 1.5).len(), 3);
    }

    #[test]
    fn empty_tree_has_no_nearest() {
        let tree = KdTree::new();
        assert!(tree.nearest([0.0, 0.0]).is_none());
        assert!(!tree.any_within([0.0, 0.0], 1.0));
    }
}
