//! Self-repair on link loss (annex B §III-C "Self-recovery", §1.3.3): drive to the closest
//! reachable place predicted above RSS_min (else a known AP, else the mission start), then
//! replan to the goal.

use serde::{Deserialize, Serialize};

use crate::geom::{Point, dist};
use crate::rcamp::search::snap;
use crate::rcamp::{Objective, Plan, PlanError, Rcamp};
use crate::wmg::RssField;

/// Self-repair settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RepairConfig {
    /// A target must have predicted RSS at least this, dBm.
    pub rss_min_dbm: f64,
    /// Standard deviations subtracted from the predicted mean before comparing with RSS_min.
    pub confidence_sigmas: f64,
    /// Weight of the straight-line distance from a target to the goal, added to the path
    /// distance from the robot (0: purely the closest, as §1.3.3 says).
    pub goal_weight: f64,
    /// Closest candidates tried with a full RCAMP search before the fallbacks.
    pub max_candidates: usize,
    /// A known AP position is moved onto the traversable map within this radius, m.
    pub ap_snap_radius_m: f64,
    /// Predicted-good places closer to the robot than this are not targets, m: the robot is
    /// there without a link, which outweighs the map's prediction.
    pub min_target_distance_m: f64,
}

impl Default for RepairConfig {
    /// RSS_min 5 dB above the -85 dBm connection threshold (our margin for fading), one
    /// standard deviation of confidence, five candidates, APs snapped within 3 m, targets at
    /// least 2 m away (about the path follower's tolerance plus a robot).
    fn default() -> Self {
        Self {
            rss_min_dbm: -80.0,
            confidence_sigmas: 1.0,
            goal_weight: 0.0,
            max_candidates: 5,
            ap_snap_radius_m: 3.0,
            min_target_distance_m: 2.0,
        }
    }
}

/// Which kind of place the repair drives to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RepairTarget {
    /// The closest reachable location predicted above RSS_min.
    PredictedAboveRssMin,
    /// A known AP position (index into the list given).
    AccessPoint(usize),
    /// The mission start, where the link was known to work.
    Start,
}

/// The repair: a path to a connection-safe place, then one to the goal.
#[derive(Debug, Clone, PartialEq)]
pub struct RepairPlan {
    /// Where the robot goes to reconnect, m.
    pub target: Point,
    /// Why that place.
    pub kind: RepairTarget,
    /// Path from the robot to the target (RCAMP objective).
    pub to_target: Plan,
    /// Path from the target to the goal (hierarchical, else RCAMP), when a goal was given.
    pub to_goal: Option<Result<Plan, PlanError>>,
}

/// Plans the self-repair from `robot` after link loss. `start` is the mission start (None when
/// the robot has since been there without a link) and
/// `known_aps` any AP positions known to the mission (may be empty).
pub fn self_repair(
    rcamp: &Rcamp,
    robot: Point,
    goal: Option<Point>,
    start: Option<Point>,
    known_aps: &[Point],
    field: &dyn RssField,
    cfg: &RepairConfig,
) -> Result<RepairPlan, PlanError> {
    let terrain = rcamp.terrain();
    let from = snap(terrain, robot, rcamp.config().search.snap_radius_m)
        .ok_or(PlanError::StartBlocked(robot))?;
    let geo = terrain.geodesic_from(from);
    let g = *terrain.grid();
    let bound = |p: Point| {
        let pr = field.predict(p);
        pr.mean_dbm - cfg.confidence_sigmas * pr.var_db2.max(0.0).sqrt()
    };

    // Reachable cells by path distance; with no goal weight the first good ones are the closest,
    // so the field is only evaluated until enough candidates are found.
    let mut reachable: Vec<(f64, usize)> = (0..g.len())
        .filter(|&k| geo[k].is_finite())
        .map(|k| (geo[k], k))
        .collect();
    if cfg.goal_weight > 0.0
        && let Some(goal) = goal
    {
        for (score, k) in &mut reachable {
            *score += cfg.goal_weight * dist(g.center_of_index(*k), goal);
        }
    }
    reachable.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut candidates: Vec<Point> = Vec::new();
    for &(_, k) in &reachable {
        let c = g.center_of_index(k);
        if dist(c, robot) >= cfg.min_target_distance_m
            && bound(c) >= cfg.rss_min_dbm
            && candidates.iter().all(|q| dist(*q, c) > 1.0)
        {
            candidates.push(c);
            if candidates.len() >= cfg.max_candidates {
                break;
            }
        }
    }

    let mut tried: Vec<(Point, RepairTarget)> = candidates
        .into_iter()
        .map(|c| (c, RepairTarget::PredictedAboveRssMin))
        .collect();
    let mut aps: Vec<(f64, Point, usize)> = known_aps
        .iter()
        .enumerate()
        .filter_map(|(i, ap)| {
            let p = terrain.nearest_traversable(*ap, cfg.ap_snap_radius_m)?;
            let (ci, cj) = g.cell_of(p)?;
            Some((geo[g.index(ci, cj)], p, i))
        })
        .filter(|(d, _, _)| d.is_finite())
        .collect();
    aps.sort_by(|a, b| a.0.total_cmp(&b.0));
    tried.extend(
        aps.into_iter()
            .map(|(_, p, i)| (p, RepairTarget::AccessPoint(i))),
    );
    tried.extend(start.map(|s| (s, RepairTarget::Start)));

    let mut last_err = PlanError::NoPath {
        objective: Objective::Rcamp,
        expansions: 0,
    };
    for (target, kind) in tried {
        match rcamp.plan(from, target, field, Objective::Rcamp) {
            Ok(to_target) => {
                let to_goal = goal.map(|goal| {
                    rcamp
                        .plan(
                            target,
                            goal,
                            field,
                            Objective::Hierarchical {
                                rss_min_dbm: cfg.rss_min_dbm,
                            },
                        )
                        .or_else(|_| rcamp.plan(target, goal, field, Objective::Rcamp))
                });
                log::info!(
                    "self-repair: {kind:?} at ({:.1}, {:.1}), {:.1} m away",
                    target[0],
                    target[1],
                    to_target.length_m
                );
                return Ok(RepairPlan {
                    target,
                    kind,
                    to_target,
                    to_goal,
                });
            }
            Err(e) => last_err = e,
        }
    }
    Err(last_err)
}
