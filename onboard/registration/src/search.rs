//! Neighbour search in 3-D: a k-d tree over a cloud's points.
//!
//! kiddo's immutable tree: built once per cloud (the planner never adds points), cache-friendly,
//! and it takes any number of points on one axis-aligned plane (walls and floors of a voxel
//! grid), where its mutable tree panics past its bucket size.

use std::num::NonZero;

use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// A k-d tree over a set of 3-D points; queries answer indices into that set.
pub struct Tree3 {
    tree: Option<ImmutableKdTree<f32, 3>>,
}

impl Tree3 {
    /// A tree over these points (an empty set answers no neighbour).
    pub fn new(points: &[[f32; 3]]) -> Self {
        let tree = (!points.is_empty()).then(|| ImmutableKdTree::new_from_slice(points));
        Self { tree }
    }

    /// Indices and squared distances of the points within `radius` of `q`, in no order.
    pub fn within(&self, q: &[f32; 3], radius: f32) -> Vec<(usize, f32)> {
        match &self.tree {
            Some(t) => t
                .within_unsorted::<SquaredEuclidean>(q, radius * radius)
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
