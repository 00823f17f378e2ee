//! The randomized A* of annex B §III-C.3: a tree rooted at the robot, grown on the traversable
//! map by drawing children with probability inversely proportional to their traversability
//! cost, visited nodes in a kd-tree, and a priority queue on the total cost J (eq. 11).

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geom::{Point, dist, dist2, path_length};
use crate::kdtree::KdTree;
use crate::rcamp::cost::CostModel;
use crate::rcamp::{Objective, Plan, PlanError, SearchConfig};
use crate::terrain::{Ordered, Terrain};

/// One search problem.
pub struct Request {
    /// Robot position, m.
    pub start: Point,
    /// Goal, m.
    pub goal: Point,
    /// Nodes must stay within this disc (centre, radius) — the local planner's window.
    pub window: Option<(Point, f64)>,
    /// Seed of the child draws.
    pub seed: u64,
    /// Planning time charged per expansion, s (for π2's decay).
    pub expansion_time_s: f64,
    /// What is minimised (for the report).
    pub objective: Objective,
}

struct Node {
    p: Point,
    parent: usize,
    j: f64,
    is_goal: bool,
}

/// Moves `p` onto the traversable map if it lies within `radius` of it.
pub fn snap(terrain: &Terrain, p: Point, radius: f64) -> Option<Point> {
    if terrain.is_traversable(p) {
        Some(p)
    } else {
        terrain.nearest_traversable(p, radius)
    }
}

/// Runs the search.
pub fn search(
    terrain: &Terrain,
    cost: &CostModel,
    cfg: &SearchConfig,
    req: &Request,
) -> Result<Plan, PlanError> {
    let finite = |p: Point| p[0].is_finite() && p[1].is_finite();
    if !finite(req.start) || !finite(req.goal) {
        return Err(PlanError::Invalid(format!(
            "start {:?} and goal {:?} must be finite",
            req.start, req.goal
        )));
    }
    if !(cfg.min_step_m > 0.0 && cfg.max_step_m >= cfg.min_step_m && cfg.check_step_m > 0.0) {
        return Err(PlanError::Invalid(
            "need 0 < min_step_m <= max_step_m and check_step_m > 0".into(),
        ));
    }
    let start =
        snap(terrain, req.start, cfg.snap_radius_m).ok_or(PlanError::StartBlocked(req.start))?;
    let goal =
        snap(terrain, req.goal, cfg.snap_radius_m).ok_or(PlanError::GoalBlocked(req.goal))?;
    if let Objective::Hierarchical { rss_min_dbm } = req.objective
        && !cost.point_ok(goal)
    {
        return Err(PlanError::GoalBelowRssMin {
            goal,
            rss_dbm: cost.rss_bound(goal),
            rss_min_dbm,
        });
    }
    let in_window = |p: Point| req.window.is_none_or(|(c, r)| dist2(p, c) <= r * r);

    let mut rng = ChaCha8Rng::seed_from_u64(req.seed);
    let mut nodes = vec![Node {
        p: start,
        parent: usize::MAX,
        j: 0.0,
        is_goal: false,
    }];
    let mut visited = KdTree::new();
    visited.insert(start, 0);
    let mut queue = BinaryHeap::new();
    queue.push(Reverse((Ordered(0.0), 0usize)));
    let mut expansions = 0;
    let g = *terrain.grid();
    let mut candidates: Vec<(f64, Point)> = Vec::new();

    while let Some(Reverse((_, k))) = queue.pop() {
        if nodes[k].is_goal {
            return Ok(extract(&nodes, k, expansions, req.objective));
        }
        if expansions >= cfg.max_expansions {
            break;
        }
        expansions += 1;
        let t = expansions as f64 * req.expansion_time_s;
        let n = nodes[k].p;
        let jn = nodes[k].j;
        // δ(n): the robot clearance at n bounds the neighbourhood N(n).
        let delta = terrain.clearance(n).clamp(cfg.min_step_m, cfg.max_step_m);

        if dist(n, goal) <= delta.max(cfg.goal_tolerance_m)
            && cost.edge_ok(n, goal, cfg.check_step_m)
        {
            let j = jn + cost.step(n, goal, goal, t); // annex B eq. 11: J = Σ c(n_{i-1}, n_i)
            nodes.push(Node {
                p: goal,
                parent: k,
                j,
                is_goal: true,
            });
            queue.push(Reverse((Ordered(j), nodes.len() - 1)));
        }

        // Cells of M_t in the ring δ/2 ≤ r ≤ δ around n (the outer half of the ball, so that
        // every child makes progress), keyed for weighted sampling without replacement with
        // weights 1/trav (Efraimidis-Spirakis: key = ln(u)/w, keep the largest).
        candidates.clear();
        let reach = (delta / g.resolution_m).ceil() as isize;
        let Some((ci, cj)) = g.cell_of(n) else {
            continue;
        };
        let (r_in2, r_out2) = ((0.5 * delta).powi(2), delta * delta);
        for j in (cj as isize - reach).max(0)..=(cj as isize + reach).min(g.ny as isize - 1) {
            for i in (ci as isize - reach).max(0)..=(ci as isize + reach).min(g.nx as isize - 1) {
                let idx = g.index(i as usize, j as usize);
                let c = g.center_of_index(idx);
                let d2 = dist2(c, n);
                let trav = terrain.cell_trav(idx);
                if d2 < r_in2 || d2 > r_out2 || !trav.is_finite() || !in_window(c) {
                    continue;
                }
                let u: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
                candidates.push((u.ln() * trav, c));
            }
        }
        let take = cfg.children_per_expansion.min(candidates.len());
        if take == 0 {
            continue;
        }
        candidates.select_nth_unstable_by(take - 1, |a, b| b.0.total_cmp(&a.0));
        for &(_, c) in &candidates[..take] {
            if visited.any_within(c, cfg.node_spacing_m) || !cost.edge_ok(n, c, cfg.check_step_m) {
                continue;
            }
            let j = jn + cost.step(n, c, goal, t);
            nodes.push(Node {
                p: c,
                parent: k,
                j,
                is_goal: false,
            });
            let id = nodes.len() - 1;
            visited.insert(c, id);
            queue.push(Reverse((Ordered(j), id)));
        }
    }
    Err(PlanError::NoPath {
        objective: req.objective,
        expansions,
    })
}

fn extract(nodes: &[Node], goal: usize, expansions: usize, objective: Objective) -> Plan {
    let mut waypoints = Vec::new();
    let mut k = goal;
    while k != usize::MAX {
        waypoints.push(nodes[k].p);
        k = nodes[k].parent;
    }
    waypoints.reverse();
    Plan {
        length_m: path_length(&waypoints),
        cost: nodes[goal].j,
        waypoints,
        expansions,
        nodes: nodes.len(),
        objective,
    }
}
