//! Bidirectional growth (annex A remark 3.1): trees from start and goal take turns; each new
//! node of one tree is the target of an extension of the other, and they meet when that
//! extension comes within the goal tolerance. Motions are reversible (straight lines, and CBP
//! trajectories played backwards keep their speeds and clearances), so the goal tree's edges are
//! executed in reverse.

use super::report::{Search, finish};
use super::sampler::Sampler;
use super::single::extend;
use super::steer::{Steer, edge_cost};
use super::tree::Tree;
use super::{PlanConfig, PlanResult};
use crate::geom::pose_distance;
use crate::scene::Scene;
use crate::state::State;
use std::time::Instant;

/// Grows the two trees until they meet or the sample budget is spent.
pub(crate) fn grow(scene: &Scene, cfg: &PlanConfig) -> PlanResult {
    let t0 = Instant::now();
    let world = scene.world();
    let start = State::in_formation(world.start, &world.formation).q;
    let goal = State::in_formation(world.goal, &world.formation).q;
    let mut trees = [Tree::new(&start, false), Tree::new(&goal, false)];
    let mut steer = Steer::new(scene, cfg.cbp);
    let mut sampler = Sampler::new(scene, cfg.seed, cfg.sample_margin_m);
    // (node in the start tree, node in the goal tree)
    let mut meet =
        (pose_distance(&world.start, &world.goal) <= cfg.goal_tolerance).then_some((0, 0));
    let mut iterations = 0;
    let mut a = 0; // index of the tree that extends toward the sample
    while meet.is_none() && iterations < cfg.max_nodes && !cfg.out_of_time(iterations, t0) {
        iterations += 1;
        let b = 1 - a;
        // Every N-th sample is the other tree's root, the bidirectional form of goal sampling.
        let x_rand = if cfg.goal_every > 0 && iterations % cfg.goal_every == 0 {
            trees[b].poses[0]
        } else {
            sampler.sample()
        };
        let near = trees[a].nearest(&x_rand);
        let from = trees[a].state(near).to_vec();
        if let Some(ext) = extend(&mut steer, cfg.method, &from, &x_rand) {
            let cost = trees[a].cost[near as usize] + edge_cost(scene, &from, &ext.edge);
            let a_new = trees[a].add(&ext.end, near, ext.edge, cost);
            let target = trees[a].poses[a_new as usize];
            let nb = trees[b].nearest(&target);
            let mut b_node = (pose_distance(&trees[b].poses[nb as usize], &target)
                <= cfg.goal_tolerance)
                .then_some(nb);
            if b_node.is_none() {
                let from_b = trees[b].state(nb).to_vec();
                if let Some(eb) = extend(&mut steer, cfg.method, &from_b, &target) {
                    let cost = trees[b].cost[nb as usize] + edge_cost(scene, &from_b, &eb.edge);
                    let b_new = trees[b].add(&eb.end, nb, eb.edge, cost);
                    if pose_distance(&trees[b].poses[b_new as usize], &target) <= cfg.goal_tolerance
                    {
                        b_node = Some(b_new);
                    }
                }
            }
            if let Some(bn) = b_node {
                meet = Some(if a == 0 { (a_new, bn) } else { (bn, a_new) });
            }
        }
        a = 1 - a;
    }
    let time_s = t0.elapsed().as_secs_f64();
    let motion = meet.map(|(s, g)| {
        let mut m = trees[0].motion_to(scene, s);
        let back = trees[1].motion_to(scene, g);
        let n = trees[1].state_len();
        for c in back.chunks_exact(n).rev() {
            m.extend_from_slice(c);
        }
        m
    });
    let search = Search {
        iterations,
        time_s,
        stats: steer.stats,
        qp_solves: steer.qp_solves(),
    };
    finish(scene, cfg, search, &[&trees[0], &trees[1]], motion)
}
