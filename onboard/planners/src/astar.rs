//! A* on the occupancy grid (8-connected, octile heuristic, no corner cutting), then
//! line-of-sight shortcutting so the follower gets few, straight segments.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::grid::OccupancyGrid;

/// Why there is no path, or the path.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanOutcome {
    /// A path from (near) the start to the goal, world coordinates.
    Path {
        /// Waypoints.
        waypoints: Vec<(f64, f64)>,
        /// The start was inside the inflated obstacles; the path begins at the nearest free cell.
        start_blocked: bool,
    },
    /// The start or goal is outside the map.
    OutsideMap,
    /// The goal is inside an (inflated) obstacle.
    GoalBlocked,
    /// No free cell near the start.
    StartBlocked,
    /// The free space does not connect start and goal.
    NoPath,
}

#[derive(Copy, Clone, PartialEq)]
struct Open {
    f: f64,
    g: f64,
    cell: usize,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on f, ties broken toward larger g (deeper nodes) and then cell index, so the
        // search is deterministic.
        other
            .f
            .total_cmp(&self.f)
            .then_with(|| self.g.total_cmp(&other.g))
            .then_with(|| other.cell.cmp(&self.cell))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// How far (cells) to look for a free cell when the start lies in the inflated margin.
const START_ESCAPE_CELLS: i64 = 10;

/// Plans from `start` to `goal` on `grid`.
pub fn plan_path(grid: &OccupancyGrid, start: (f64, f64), goal: (f64, f64)) -> PlanOutcome {
    let (Some(s), Some(g)) = (grid.cell(start.0, start.1), grid.cell(goal.0, goal.1)) else {
        return PlanOutcome::OutsideMap;
    };
    if grid.blocked(g.0, g.1) {
        return PlanOutcome::GoalBlocked;
    }
    let mut start_blocked = false;
    let s = if grid.blocked(s.0, s.1) {
        start_blocked = true;
        match nearest_free(grid, s) {
            Some(c) => c,
            None => return PlanOutcome::StartBlocked,
        }
    } else {
        s
    };
    let w = grid.width();
    let idx = |c: (usize, usize)| c.1 * w + c.0;
    let n = w * grid.height();
    let mut g_cost = vec![f64::INFINITY; n];
    let mut parent = vec![usize::MAX; n];
    let mut closed = vec![false; n];
    let h = |c: usize| octile(c % w, c / w, g.0, g.1);
    let mut open = BinaryHeap::new();
    g_cost[idx(s)] = 0.0;
    open.push(Open {
        f: h(idx(s)),
        g: 0.0,
        cell: idx(s),
    });
    let goal_idx = idx(g);
    while let Some(Open { g: gc, cell, .. }) = open.pop() {
        if closed[cell] {
            continue;
        }
        closed[cell] = true;
        if cell == goal_idx {
            break;
        }
        let (ci, cj) = ((cell % w) as i64, (cell / w) as i64);
        for (di, dj, cost) in NEIGHBOURS {
            let (ni, nj) = (ci + di, cj + dj);
            if ni < 0 || nj < 0 || grid.blocked(ni as usize, nj as usize) {
                continue;
            }
            // No corner cutting: a diagonal step needs both side cells free.
            if di != 0
                && dj != 0
                && (grid.blocked((ci + di) as usize, cj as usize)
                    || grid.blocked(ci as usize, (cj + dj) as usize))
            {
                continue;
            }
            let next = nj as usize * w + ni as usize;
            let ng = gc + cost;
            if ng < g_cost[next] {
                g_cost[next] = ng;
                parent[next] = cell;
                open.push(Open {
                    f: ng + h(next),
                    g: ng,
                    cell: next,
                });
            }
        }
    }
    if !closed[goal_idx] {
        return PlanOutcome::NoPath;
    }
    let mut cells = vec![goal_idx];
    let mut c = goal_idx;
    while parent[c] != usize::MAX {
        c = parent[c];
        cells.push(c);
    }
    cells.reverse();
    let mut pts: Vec<(f64, f64)> = cells.iter().map(|&c| grid.center(c % w, c / w)).collect();
    // The exact goal rather than its cell centre.
    if let Some(last) = pts.last_mut() {
        *last = goal;
    }
    PlanOutcome::Path {
        waypoints: shortcut(grid, &pts),
        start_blocked,
    }
}

const D: f64 = std::f64::consts::SQRT_2;
const NEIGHBOURS: [(i64, i64, f64); 8] = [
    (1, 0, 1.0),
    (-1, 0, 1.0),
    (0, 1, 1.0),
    (0, -1, 1.0),
    (1, 1, D),
    (1, -1, D),
    (-1, 1, D),
    (-1, -1, D),
];

fn octile(i: usize, j: usize, gi: usize, gj: usize) -> f64 {
    let dx = (i as f64 - gi as f64).abs();
    let dy = (j as f64 - gj as f64).abs();
    dx.max(dy) + (D - 1.0) * dx.min(dy)
}

fn nearest_free(grid: &OccupancyGrid, s: (usize, usize)) -> Option<(usize, usize)> {
    let mut best: Option<((usize, usize), i64)> = None;
    for dj in -START_ESCAPE_CELLS..=START_ESCAPE_CELLS {
        for di in -START_ESCAPE_CELLS..=START_ESCAPE_CELLS {
            let (i, j) = (s.0 as i64 + di, s.1 as i64 + dj);
            if i < 0 || j < 0 || grid.blocked(i as usize, j as usize) {
                continue;
            }
            let d = di * di + dj * dj;
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some(((i as usize, j as usize), d));
            }
        }
    }
    best.map(|(c, _)| c)
}

/// Greedy line-of-sight shortcutting: from each kept point, jump to the farthest visible one.
fn shortcut(grid: &OccupancyGrid, pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let Some(&first) = pts.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut i = 0;
    while i + 1 < pts.len() {
        let mut j = pts.len() - 1;
        while j > i + 1 && !grid.line_free(pts[i], pts[j]) {
            j -= 1;
        }
        out.push(pts[j]);
        i = j;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use settings::world::{Bounds, Circle, Obstacle, Polygon};

    fn wall_world() -> OccupancyGrid {
        // A wall across the middle with a gap at the top.
        let wall = Polygon {
            points: vec![[4.8, 0.0], [5.2, 0.0], [5.2, 7.0], [4.8, 7.0]],
        };
        OccupancyGrid::new(
            Bounds {
                min_x: 0.0,
                min_y: 0.0,
                max_x: 10.0,
                max_y: 10.0,
            },
            0.1,
            0.4,
            &[Obstacle::Polygon(wall)],
        )
    }

    #[test]
    fn finds_the_gap_and_keeps_the_path_free() {
        let g = wall_world();
        let PlanOutcome::Path {
            waypoints,
            start_blocked,
        } = plan_path(&g, (1.0, 1.0), (9.0, 1.0))
        else {
            panic!("no path")
        };
        assert!(!start_blocked);
        assert!(
            waypoints.iter().any(|p| p.1 > 7.0),
            "path must go through the gap: {waypoints:?}"
        );
        for w in waypoints.windows(2) {
            assert!(g.line_free(w[0], w[1]), "segment {w:?} crosses an obstacle");
        }
        assert_eq!(*waypoints.last().expect("non-empty"), (9.0, 1.0));
    }

    #[test]
    fn reports_blocked_goal_and_disconnected_space() {
        let g = wall_world();
        assert_eq!(
            plan_path(&g, (1.0, 1.0), (5.0, 3.0)),
            PlanOutcome::GoalBlocked
        );
        assert_eq!(
            plan_path(&g, (1.0, 1.0), (50.0, 3.0)),
            PlanOutcome::OutsideMap
        );
        let mut closed = wall_world();
        closed.add(&Obstacle::Polygon(Polygon {
            points: vec![[4.8, 6.0], [5.2, 6.0], [5.2, 10.0], [4.8, 10.0]],
        }));
        assert_eq!(
            plan_path(&closed, (1.0, 1.0), (9.0, 1.0)),
            PlanOutcome::NoPath
        );
    }

    #[test]
    fn start_in_the_margin_escapes_to_the_nearest_free_cell() {
        let g = OccupancyGrid::new(
            Bounds {
                min_x: 0.0,
                min_y: 0.0,
                max_x: 10.0,
                max_y: 10.0,
            },
            0.1,
            0.5,
            &[Obstacle::Circle(Circle {
                x: 5.0,
                y: 5.0,
                r: 1.0,
            })],
        );
        match plan_path(&g, (6.3, 5.0), (9.0, 9.0)) {
            PlanOutcome::Path { start_blocked, .. } => assert!(start_blocked),
            other => panic!("{other:?}"),
        }
    }
}
