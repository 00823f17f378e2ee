//! Single-tree growth: algorithm 1 with goal sampling every N-th sample, and its RRT* form with
//! choose-parent and rewiring (annex A remark 3.1).

use super::report::{Search, finish};
use super::sampler::Sampler;
use super::steer::{Extension, Steer, edge_cost};
use super::tree::Tree;
use super::{Method, PlanConfig, PlanResult, Variant};
use crate::geom::{Pose, pose_distance};
use crate::scene::Scene;
use crate::state::{State, pose_of};
use std::time::Instant;

/// SELECT_INPUT and NEW_STATE for the configured method.
pub(super) fn extend(
    steer: &mut Steer<'_>,
    method: Method,
    from: &[f64],
    to: &Pose,
) -> Option<Extension> {
    match method {
        Method::Li => steer.extend_li(from, to),
        Method::Cbp => steer.extend_cbp(from, to),
    }
}

/// Grows one tree from the start until a node is within the goal tolerance or the sample
/// budget is spent.
pub(crate) fn grow(scene: &Scene, cfg: &PlanConfig) -> PlanResult {
    let t0 = Instant::now();
    let world = scene.world();
    let goal = world.goal;
    let start = State::in_formation(world.start, &world.formation).q;
    let star = cfg.variant == Variant::RrtStar;
    let mut tree = Tree::new(&start, star);
    let mut steer = Steer::new(scene, cfg.cbp);
    let mut sampler = Sampler::new(scene, cfg.seed, cfg.sample_margin_m);
    let mut found = (pose_distance(&world.start, &goal) <= cfg.goal_tolerance).then_some(0);
    let mut iterations = 0;
    while found.is_none() && iterations < cfg.max_nodes && !cfg.out_of_time(iterations, t0) {
        iterations += 1;
        let x_rand = if cfg.goal_every > 0 && iterations % cfg.goal_every == 0 {
            goal
        } else {
            sampler.sample()
        };
        let near = tree.nearest(&x_rand);
        let from = tree.state(near).to_vec();
        let Some(ext) = extend(&mut steer, cfg.method, &from, &x_rand) else {
            continue;
        };
        let id = if star {
            star_insert(&mut tree, &mut steer, cfg, near, ext)
        } else {
            let cost = tree.cost[near as usize] + edge_cost(scene, &from, &ext.edge);
            tree.add(&ext.end, near, ext.edge, cost)
        };
        if pose_distance(&tree.poses[id as usize], &goal) <= cfg.goal_tolerance {
            found = Some(id);
        }
    }
    let time_s = t0.elapsed().as_secs_f64();
    let motion = found.map(|id| tree.motion_to(scene, id));
    let search = Search {
        iterations,
        time_s,
        stats: steer.stats,
        qp_solves: steer.qp_solves(),
    };
    finish(scene, cfg, search, &[&tree], motion)
}

/// RRT*: picks the cheapest neighbour that connects exactly to the new state as its parent,
/// then rewires neighbours through the new node where that is cheaper. Costs are path lengths
/// in the (x, y, θ) metric.
fn star_insert(
    tree: &mut Tree,
    steer: &mut Steer<'_>,
    cfg: &PlanConfig,
    near: u32,
    ext: Extension,
) -> u32 {
    let scene = steer.scene;
    let new_pose = pose_of(&ext.end);
    let mut parent = near;
    let mut cost = tree.cost[near as usize] + edge_cost(scene, tree.state(near), &ext.edge);
    let (mut edge, mut end) = (ext.edge, ext.end);
    let neighbours: Vec<(u32, f64)> = tree
        .within(&new_pose, cfg.star_radius)
        .into_iter()
        .take(cfg.star_neighbours)
        .collect();
    for &(k, d) in &neighbours {
        if k == near || tree.cost[k as usize] + d >= cost {
            continue;
        }
        let from = tree.state(k).to_vec();
        if let Some(c) = steer.connect_exact(&from, &new_pose) {
            let cc = tree.cost[k as usize] + edge_cost(scene, &from, &c.edge);
            if cc < cost {
                (parent, cost, edge, end) = (k, cc, c.edge, c.end);
            }
        }
    }
    let id = tree.add(&end, parent, edge, cost);
    for &(k, d) in &neighbours {
        if k == parent || cost + d >= tree.cost[k as usize] {
            continue;
        }
        let target = tree.poses[k as usize];
        if let Some(c) = steer.connect_exact(&end, &target) {
            let cc = cost + edge_cost(scene, &end, &c.edge);
            if cc < tree.cost[k as usize] {
                tree.reparent(k, id, c.edge, cc);
            }
        }
    }
    id
}
