//! The plan result: success, effort, the densified path and its clearances, and the trees.

use super::steer::SteerStats;
use super::tree::{ROOT, Tree};
use super::{Method, PlanConfig, Variant};
use crate::geom::Pose;
use crate::scene::Scene;
use crate::state::{State, max_formation_error, robot_count, robot_of};
use serde::Serialize;

/// One tree, for drawing: node poses and parent indices.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanTree {
    /// Virtual-structure pose of every node.
    pub poses: Vec<Pose>,
    /// Parent of every node (`None` for the root).
    pub parents: Vec<Option<u32>>,
}

/// What a planner run found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanResult {
    /// Whether a node came within the goal tolerance.
    pub success: bool,
    /// SELECT_INPUT method.
    pub method: Method,
    /// RRT variant.
    pub variant: Variant,
    /// Nodes in the tree(s), roots included.
    pub nodes: usize,
    /// Samples drawn (iterations of algorithm 1).
    pub iterations: usize,
    /// Wall time of the search, s.
    pub time_s: f64,
    /// The executed motion from start to goal, one state per step (≤ 0.2 s apart); empty on
    /// failure.
    pub path: Vec<State>,
    /// Per robot, the least distance from the robot to an obstacle surface along `path`, m
    /// (infinite, serialised as null, when there are no obstacles).
    pub min_clearance: Vec<f64>,
    /// Whether every entry of `min_clearance` is at least the world's clearance.
    pub clearance_ok: bool,
    /// Length of the virtual structure's path in the plane, m.
    pub path_length_m: f64,
    /// Largest distance of a robot from its slot along `path`, m.
    pub max_formation_error_m: f64,
    /// CBP runs made by SELECT_INPUT.
    pub cbp_runs: usize,
    /// QPs solved.
    pub qp_solves: usize,
    /// Linear interpolations tried.
    pub li_tries: usize,
    /// CBP runs that gave no node: [QP not solved, collision, no progress, bad input].
    pub cbp_failures: [usize; 4],
    /// The tree(s) (start tree first), when `keep_tree` is set.
    pub trees: Vec<PlanTree>,
}

/// Effort figures of a finished search.
pub(super) struct Search {
    pub iterations: usize,
    pub time_s: f64,
    pub stats: SteerStats,
    pub qp_solves: usize,
}

/// Builds the result from the trees and the motion found (flat states), if any.
pub(super) fn finish(
    scene: &Scene,
    cfg: &PlanConfig,
    search: Search,
    trees: &[&Tree],
    motion: Option<Vec<f64>>,
) -> PlanResult {
    let world = scene.world();
    let m = world.formation.len();
    let n = crate::state::state_len(m);
    let path: Vec<State> = motion
        .as_deref()
        .unwrap_or(&[])
        .chunks_exact(n)
        .map(|c| State::from_q(c.to_vec()))
        .collect();
    let mut min_clearance = vec![f64::INFINITY; if path.is_empty() { 0 } else { m }];
    let mut length = 0.0;
    let mut formation_error: f64 = 0.0;
    for (k, s) in path.iter().enumerate() {
        for (i, c) in min_clearance
            .iter_mut()
            .enumerate()
            .take(robot_count(s.q.len()))
        {
            *c = c.min(scene.grid().surface_distance(robot_of(&s.q, i)));
        }
        formation_error = formation_error.max(max_formation_error(&s.q, &world.formation));
        if k > 0 {
            let (a, b) = (path[k - 1].pose(), s.pose());
            length += (b.x - a.x).hypot(b.y - a.y);
        }
    }
    let success = !path.is_empty();
    PlanResult {
        success,
        method: cfg.method,
        variant: cfg.variant,
        nodes: trees.iter().map(|t| t.len()).sum(),
        iterations: search.iterations,
        time_s: search.time_s,
        clearance_ok: success && min_clearance.iter().all(|&c| c >= world.clearance),
        min_clearance,
        path,
        path_length_m: length,
        max_formation_error_m: formation_error,
        cbp_runs: search.stats.cbp_runs,
        qp_solves: search.qp_solves,
        li_tries: search.stats.li_tries,
        cbp_failures: search.stats.cbp_failures,
        trees: if cfg.keep_tree {
            trees
                .iter()
                .map(|t| PlanTree {
                    poses: t.poses.clone(),
                    parents: t.parent.iter().map(|&p| (p != ROOT).then_some(p)).collect(),
                })
                .collect()
        } else {
            Vec::new()
        },
    }
}
