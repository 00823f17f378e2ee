//! Storage of one RRT: states, edges, costs and the nearest-neighbour index.

use super::steer::{Edge, edge_states};
use crate::geom::Pose;
use crate::kdtree::KdTree;
use crate::scene::Scene;
use crate::state::pose_of;

/// No parent (the root).
pub(crate) const ROOT: u32 = u32::MAX;

/// One tree of the planner.
pub(crate) struct Tree {
    /// Length of a state vector.
    n: usize,
    states: Vec<f64>,
    pub poses: Vec<Pose>,
    pub parent: Vec<u32>,
    pub edges: Vec<Edge>,
    pub cost: Vec<f64>,
    /// Children lists, kept only for RRT* rewiring.
    pub children: Option<Vec<Vec<u32>>>,
    kd: KdTree,
}

impl Tree {
    /// A tree holding only `root`.
    pub fn new(root: &[f64], keep_children: bool) -> Self {
        let mut t = Self {
            n: root.len(),
            states: Vec::new(),
            poses: Vec::new(),
            parent: Vec::new(),
            edges: Vec::new(),
            cost: Vec::new(),
            children: keep_children.then(Vec::new),
            kd: KdTree::new(),
        };
        t.add(root, ROOT, Edge::Root, 0.0);
        t
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.parent.len()
    }

    /// State of node `i`.
    pub fn state(&self, i: u32) -> &[f64] {
        &self.states[i as usize * self.n..][..self.n]
    }

    /// Adds a node and returns its index.
    pub fn add(&mut self, q: &[f64], parent: u32, edge: Edge, cost: f64) -> u32 {
        let id = self.parent.len() as u32;
        self.states.extend_from_slice(q);
        let p = pose_of(q);
        self.poses.push(p);
        self.parent.push(parent);
        self.edges.push(edge);
        self.cost.push(cost);
        if let Some(ch) = self.children.as_mut() {
            ch.push(Vec::new());
            if parent != ROOT {
                ch[parent as usize].push(id);
            }
        }
        self.kd.insert([p.x, p.y, p.theta], id);
        id
    }

    /// The node nearest to `pose` in the (x, y, θ) metric.
    pub fn nearest(&mut self, pose: &Pose) -> u32 {
        self.kd
            .nearest(&[pose.x, pose.y, pose.theta])
            .map_or(0, |(id, _)| id)
    }

    /// Nodes within `radius` of `pose`, nearest first.
    pub fn within(&mut self, pose: &Pose, radius: f64) -> Vec<(u32, f64)> {
        self.kd.within(&[pose.x, pose.y, pose.theta], radius)
    }

    /// Moves node `i` under `parent` with a new edge and cost, and shifts the costs of its
    /// descendants by the same amount (RRT* rewiring).
    pub fn reparent(&mut self, i: u32, parent: u32, edge: Edge, cost: f64) {
        let delta = cost - self.cost[i as usize];
        let old = self.parent[i as usize];
        self.parent[i as usize] = parent;
        self.edges[i as usize] = edge;
        let Some(ch) = self.children.as_mut() else {
            self.cost[i as usize] = cost;
            return;
        };
        if old != ROOT {
            ch[old as usize].retain(|&c| c != i);
        }
        ch[parent as usize].push(i);
        let mut stack = vec![i];
        while let Some(k) = stack.pop() {
            self.cost[k as usize] += delta;
            stack.extend_from_slice(&ch[k as usize]);
        }
    }

    /// Node indices from the root to `i`.
    pub fn chain(&self, i: u32) -> Vec<u32> {
        let mut out = vec![i];
        let mut k = i;
        while self.parent[k as usize] != ROOT {
            k = self.parent[k as usize];
            out.push(k);
        }
        out.reverse();
        out
    }

    /// The executed motion from the root to node `i`, flat, root state first.
    pub fn motion_to(&self, scene: &Scene, i: u32) -> Vec<f64> {
        let chain = self.chain(i);
        let mut out = self.state(chain[0]).to_vec();
        for w in chain.windows(2) {
            edge_states(
                scene,
                self.state(w[0]),
                &self.edges[w[1] as usize],
                &mut out,
            );
        }
        out
    }

    /// Length of a state vector.
    pub fn state_len(&self) -> usize {
        self.n
    }
}
