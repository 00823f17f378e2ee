//! Nearest-neighbour index over virtual-structure poses (x, y, θ) with θ periodic, for the RRT.
//!
//! Our own kd-tree rather than a crate: the metric wraps θ (annex A's state distance), which the
//! maintained kd-tree crates do not support, and the RRT inserts one point at a time. Insertion
//! descends the tree; whenever the tree has doubled since the last rebuild it is rebuilt
//! balanced (median splits), which keeps the depth logarithmic at amortised O(log n) per insert.

use std::f64::consts::PI;

const NONE: u32 = u32::MAX;
/// Below this size a rebuild is not worth it (chosen).
const MIN_REBUILD: usize = 64;

#[derive(Debug, Clone, Copy)]
struct Node {
    p: [f64; 3],
    id: u32,
    left: u32,
    right: u32,
    axis: u8,
}

/// Incremental kd-tree over points (x, y, θ), θ in (-π, π].
#[derive(Debug, Clone)]
pub struct KdTree {
    nodes: Vec<Node>,
    root: u32,
    built: usize,
    stack: Vec<(u32, f64, f64, f64)>,
}

impl Default for KdTree {
    fn default() -> Self {
        Self::new()
    }
}

/// Squared distance in the (x, y, θ) metric.
pub fn metric2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    let dt = hal::angle::wrap(a[2] - b[2]);
    dx * dx + dy * dy + dt * dt
}

/// Distance on the circle from angle `q` to the arc [lo, hi] (lo ≤ hi, both in [-π, π]).
fn arc_distance(q: f64, lo: f64, hi: f64) -> f64 {
    if q >= lo && q <= hi {
        0.0
    } else {
        hal::angle::wrap(q - lo)
            .abs()
            .min(hal::angle::wrap(q - hi).abs())
    }
}

impl KdTree {
    /// An empty tree.
    pub fn new() -> Self {
        Self {
            nodes: Vec::new(),
            root: NONE,
            built: 0,
            stack: Vec::new(),
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// Adds point `p` (θ wrapped on the way in) with identifier `id`.
    pub fn insert(&mut self, p: [f64; 3], id: u32) {
        let p = [p[0], p[1], hal::angle::wrap(p[2])];
        let idx = self.nodes.len() as u32;
        if self.root == NONE {
            self.nodes.push(Node {
                p,
                id,
                left: NONE,
                right: NONE,
                axis: 0,
            });
            self.root = idx;
            return;
        }
        let mut cur = self.root as usize;
        loop {
            let node = self.nodes[cur];
            let a = node.axis as usize;
            let go_left = p[a] < node.p[a];
            let child = if go_left { node.left } else { node.right };
            if child == NONE {
                self.nodes.push(Node {
                    p,
                    id,
                    left: NONE,
                    right: NONE,
                    axis: ((a + 1) % 3) as u8,
                });
                if go_left {
                    self.nodes[cur].left = idx;
                } else {
                    self.nodes[cur].right = idx;
                }
                break;
            }
            cur = child as usize;
        }
        if self.nodes.len() >= MIN_REBUILD && self.nodes.len() >= 2 * self.built {
            self.rebuild();
        }
    }

    fn rebuild(&mut self) {
        let mut pts: Vec<([f64; 3], u32)> = self.nodes.iter().map(|n| (n.p, n.id)).collect();
        self.nodes.clear();
        self.root = Self::build(&mut self.nodes, &mut pts, 0);
        self.built = self.nodes.len();
    }

    fn build(nodes: &mut Vec<Node>, pts: &mut [([f64; 3], u32)], depth: usize) -> u32 {
        if pts.is_empty() {
            return NONE;
        }
        let a = depth % 3;
        let mid = pts.len() / 2;
        pts.select_nth_unstable_by(mid, |x, y| x.0[a].total_cmp(&y.0[a]));
        let (p, id) = pts[mid];
        let idx = nodes.len() as u32;
        nodes.push(Node {
            p,
            id,
            left: NONE,
            right: NONE,
            axis: a as u8,
        });
        let (lower, rest) = pts.split_at_mut(mid);
        let left = Self::build(nodes, lower, depth + 1);
        let right = Self::build(nodes, &mut rest[1..], depth + 1);
        nodes[idx as usize].left = left;
        nodes[idx as usize].right = right;
        idx
    }

    /// Visits the subtrees that may hold a point closer than the current bound, nearest side
    /// first; `visit` sees each point with its squared distance and returns the new bound.
    fn search(
        &mut self,
        q: &[f64; 3],
        mut bound: f64,
        mut visit: impl FnMut(u32, f64, f64) -> f64,
    ) {
        if self.root == NONE {
            return;
        }
        let q = [q[0], q[1], hal::angle::wrap(q[2])];
        self.stack.clear();
        self.stack.push((self.root, 0.0, -PI, PI));
        while let Some((idx, lb, lo, hi)) = self.stack.pop() {
            if lb > bound {
                continue;
            }
            let node = self.nodes[idx as usize];
            bound = visit(node.id, metric2(&q, &node.p), bound);
            let a = node.axis as usize;
            let s = node.p[a];
            // Lower bounds of the two children: the split plane for x and y, the arc for θ.
            let (lb_left, lb_right, left_arc, right_arc) = if a == 2 {
                let dl = arc_distance(q[2], lo, s.max(lo));
                let dr = arc_distance(q[2], s.min(hi), hi);
                (
                    lb.max(dl * dl),
                    lb.max(dr * dr),
                    (lo, s.max(lo)),
                    (s.min(hi), hi),
                )
            } else {
                let d = q[a] - s;
                let far = lb.max(d * d);
                if d < 0.0 {
                    (lb, far, (lo, hi), (lo, hi))
                } else {
                    (far, lb, (lo, hi), (lo, hi))
                }
            };
            let left = (node.left, lb_left, left_arc.0, left_arc.1);
            let right = (node.right, lb_right, right_arc.0, right_arc.1);
            let (first, second) = if lb_left <= lb_right {
                (left, right)
            } else {
                (right, left)
            };
            for c in [second, first] {
                if c.0 != NONE && c.1 <= bound {
                    self.stack.push(c);
                }
            }
        }
    }

    /// The identifier and distance of the point nearest to `q`, or `None` when empty.
    pub fn nearest(&mut self, q: &[f64; 3]) -> Option<(u32, f64)> {
        let mut best: Option<(u32, f64)> = None;
        self.search(q, f64::INFINITY, |id, d2, bound| {
            if d2 < bound {
                best = Some((id, d2));
                d2
            } else {
                bound
            }
        });
        best.map(|(id, d2)| (id, d2.sqrt()))
    }

    /// Identifiers and distances of all points within `radius` of `q`, nearest first.
    pub fn within(&mut self, q: &[f64; 3], radius: f64) -> Vec<(u32, f64)> {
        let r2 = radius * radius;
        let mut out = Vec::new();
        self.search(q, r2, |id, d2, bound| {
            if d2 <= r2 {
                out.push((id, d2.sqrt()));
            }
            bound
        });
        out.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_point(rng: &mut ChaCha8Rng) -> [f64; 3] {
        [
            rng.random_range(-10.0..10.0),
            rng.random_range(-10.0..10.0),
            rng.random_range(-PI..PI),
        ]
    }

    #[test]
    fn nearest_and_within_match_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut tree = KdTree::new();
        let mut pts = Vec::new();
        for id in 0..3000u32 {
            // Clustered points near θ = ±π exercise the wrap.
            let mut p = random_point(&mut rng);
            if id % 3 == 0 {
                p[2] = if id % 2 == 0 { 3.1 } else { -3.1 };
            }
            tree.insert(p, id);
            pts.push(p);
            if id % 97 == 0 {
                let q = random_point(&mut rng);
                let brute = pts
                    .iter()
                    .enumerate()
                    .map(|(i, p)| (i as u32, metric2(&q, p)))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .expect("nonempty");
                let (id_k, d_k) = tree.nearest(&q).expect("nonempty");
                assert!(
                    (d_k * d_k - brute.1).abs() < 1e-12,
                    "kd {id_k} {d_k} vs {brute:?}"
                );
                let within = tree.within(&q, 2.0);
                let count = pts.iter().filter(|p| metric2(&q, p) <= 4.0).count();
                assert_eq!(within.len(), count);
            }
        }
    }

    #[test]
    fn empty_tree_has_no_nearest() {
        let mut t = KdTree::new();
        assert!(t.nearest(&[0.0, 0.0, 0.0]).is_none());
        assert!(t.is_empty());
    }
}
