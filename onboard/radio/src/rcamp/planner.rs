//! Global and local RCAMP planners over one terrain, and the replanning policy that follows map
//! and radio-map changes (annex B §III-C.3).

use crate::geom::{Point, dist, sample_segment};
use crate::rcamp::cost::CostModel;
use crate::rcamp::search::{Request, search};
use crate::rcamp::{Objective, Plan, PlanError, RcampConfig};
use crate::terrain::Terrain;
use crate::wmg::RssField;

/// The planner: a terrain (updated as the map changes) and its configuration.
#[derive(Debug, Clone)]
pub struct Rcamp {
    terrain: Terrain,
    cfg: RcampConfig,
}

impl Rcamp {
    /// A planner over `terrain`.
    pub fn new(terrain: Terrain, cfg: RcampConfig) -> Self {
        Self { terrain, cfg }
    }

    /// The terrain.
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    /// The terrain, to apply map updates ([`Terrain::apply`] bumps its version).
    pub fn terrain_mut(&mut self) -> &mut Terrain {
        &mut self.terrain
    }

    /// The configuration.
    pub fn config(&self) -> &RcampConfig {
        &self.cfg
    }

    /// Global plan from `start` to `goal` minimising `objective` over the whole map.
    pub fn plan(
        &self,
        start: Point,
        goal: Point,
        field: &dyn RssField,
        objective: Objective,
    ) -> Result<Plan, PlanError> {
        self.run(start, goal, None, field, objective)
    }

    /// The baseline: the same search with π2 = 1.
    pub fn shortest_path(&self, start: Point, goal: Point) -> Result<Plan, PlanError> {
        self.run(start, goal, None, &NoField, Objective::ShortestPath)
    }

    /// Local plan from `robot` towards the first waypoint of `global` at least `lookahead_m`
    /// along (or the last one inside the window), searched inside the window around the robot.
    pub fn plan_local(
        &self,
        robot: Point,
        global: &[Point],
        field: &dyn RssField,
        objective: Objective,
    ) -> Result<Plan, PlanError> {
        let local = self.cfg.local;
        let target = local_target(robot, global, local.lookahead_m, local.window_radius_m)
            .ok_or_else(|| PlanError::Invalid("the global path is empty".into()))?;
        self.run(
            robot,
            target,
            Some((robot, local.window_radius_m)),
            field,
            objective,
        )
    }

    fn run(
        &self,
        start: Point,
        goal: Point,
        window: Option<(Point, f64)>,
        field: &dyn RssField,
        objective: Objective,
    ) -> Result<Plan, PlanError> {
        let cost = CostModel::new(&self.terrain, field, self.cfg.cost, objective)
            .with_endpoints(start, goal);
        let req = Request {
            start,
            goal,
            window,
            seed: self.cfg.seed,
            expansion_time_s: self.cfg.cost.expansion_time_s,
            objective,
        };
        search(&self.terrain, &cost, &self.cfg.search, &req)
    }

    /// Lowest predicted RSS along a path, checked at the planner's check step, dBm (mean minus
    /// `confidence_sigmas` standard deviations, as the hierarchical constraint sees it).
    pub fn path_min_rss(&self, path: &[Point], field: &dyn RssField) -> f64 {
        let cost = CostModel::new(&self.terrain, field, self.cfg.cost, Objective::Rcamp);
        path_points(path, self.cfg.search.check_step_m)
            .map(|p| cost.rss_bound(p))
            .fold(f64::INFINITY, f64::min)
    }

    /// True when every segment of `path` is traversable on the current terrain.
    pub fn path_free(&self, path: &[Point]) -> bool {
        path.windows(2)
            .all(|w| self.terrain.segment_free(w[0], w[1]))
    }
}

/// Points along a polyline at most `step` apart.
fn path_points(path: &[Point], step: f64) -> impl Iterator<Item = Point> + '_ {
    path.first().copied().into_iter().chain(
        path.windows(2)
            .flat_map(move |w| sample_segment(w[0], w[1], step).skip(1)),
    )
}

/// The field of the baseline, never read (π2 = 1).
struct NoField;

impl RssField for NoField {
    fn predict(&self, _: Point) -> crate::wmg::Prediction {
        crate::wmg::Prediction {
            mean_dbm: 0.0,
            var_db2: 0.0,
        }
    }
    fn prior_var(&self) -> f64 {
        1.0
    }
}

/// Index of the waypoint of `path` closest to `p`.
fn closest_index(path: &[Point], p: Point) -> Option<usize> {
    (0..path.len()).min_by(|&a, &b| dist(path[a], p).total_cmp(&dist(path[b], p)))
}

fn local_target(robot: Point, global: &[Point], lookahead: f64, window: f64) -> Option<Point> {
    let first = closest_index(global, robot)?;
    let mut target = global[first];
    for &w in &global[first..] {
        if dist(w, robot) > window {
            break;
        }
        target = w;
        if dist(w, robot) >= lookahead {
            break;
        }
    }
    Some(target)
}

/// Why the global plan was recomputed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplanReason {
    /// There was no global plan yet.
    NoPlan,
    /// A map update blocked the rest of the global path.
    TerrainBlocked,
    /// The radio map changed so that the rest of the path falls below RSS_min.
    RssBelowMin,
    /// The radio map changed by `replan_radio_versions` since the last global plan.
    RadioMapChanged,
}

/// One replanning step: the local plan to follow now.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Local plan from the robot.
    pub local: Plan,
    /// Set when the global plan was recomputed in this step.
    pub replanned: Option<ReplanReason>,
}

/// Keeps a global plan to one goal valid while the robot moves and the maps change, and hands
/// out local plans.
#[derive(Debug, Clone)]
pub struct Replanner {
    goal: Point,
    objective: Objective,
    global: Option<Plan>,
    terrain_version: u64,
    radio_version: u64,
}

impl Replanner {
    /// A replanner towards `goal` minimising `objective`.
    pub fn new(goal: Point, objective: Objective) -> Self {
        Self {
            goal,
            objective,
            global: None,
            terrain_version: 0,
            radio_version: 0,
        }
    }

    /// The current global plan, if any.
    pub fn global(&self) -> Option<&Plan> {
        self.global.as_ref()
    }

    /// The goal.
    pub fn goal(&self) -> Point {
        self.goal
    }

    /// Checks the global plan against the current maps, replans it when needed, and returns a
    /// local plan from `robot`.
    pub fn step(
        &mut self,
        rcamp: &Rcamp,
        robot: Point,
        field: &dyn RssField,
    ) -> Result<Step, PlanError> {
        let reason = self.replan_reason(rcamp, robot, field);
        if reason.is_some() {
            self.global = Some(rcamp.plan(robot, self.goal, field, self.objective)?);
            self.terrain_version = rcamp.terrain().version();
            self.radio_version = field.version();
        }
        let global = self
            .global
            .as_ref()
            .map(|g| g.waypoints.as_slice())
            .unwrap_or(&[]);
        let local = rcamp.plan_local(robot, global, field, self.objective)?;
        Ok(Step {
            local,
            replanned: reason,
        })
    }

    fn replan_reason(
        &self,
        rcamp: &Rcamp,
        robot: Point,
        field: &dyn RssField,
    ) -> Option<ReplanReason> {
        let Some(plan) = &self.global else {
            return Some(ReplanReason::NoPlan);
        };
        let rest = closest_index(&plan.waypoints, robot)
            .map_or(&plan.waypoints[..], |i| &plan.waypoints[i..]);
        if rcamp.terrain().version() != self.terrain_version && !rcamp.path_free(rest) {
            return Some(ReplanReason::TerrainBlocked);
        }
        if field.version() != self.radio_version {
            if let Objective::Hierarchical { rss_min_dbm } = self.objective
                && rcamp.path_min_rss(rest, field) < rss_min_dbm
            {
                return Some(ReplanReason::RssBelowMin);
            }
            let every = rcamp.config().local.replan_radio_versions;
            if every > 0 && field.version().abs_diff(self.radio_version) >= every {
                return Some(ReplanReason::RadioMapChanged);
            }
        }
        None
    }
}
