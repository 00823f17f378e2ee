//! RCAMP behaviour on the scenario worlds of annex B.

use std::sync::OnceLock;

use super::*;
use crate::geom::{GridSpec, dist, sample_segment};
use crate::scenario::{Scenario, scenario1};
use crate::terrain::{CellClass, Primitive};
use crate::wmg::{Grf, Hyper, RadioMap};

/// Scenario 1 with a WMG learned from a 2 m survey, sampled on a 0.5 m radio map. The
/// hyperparameters are fixed (chosen for this field) to keep the debug-build test fast; their
/// fitting is tested in wmg.
fn fixture() -> &'static (Scenario, RadioMap) {
    static F: OnceLock<(Scenario, RadioMap)> = OnceLock::new();
    F.get_or_init(|| {
        let s = scenario1(0.25).expect("valid scenario");
        let survey = s.survey(0, 2.0, 1);
        let xs: Vec<_> = survey.iter().map(|m| m.position).collect();
        let ys: Vec<_> = survey.iter().map(|m| m.rss_dbm).collect();
        let h = Hyper {
            mean_dbm: -85.0,
            sigma_c_db: 12.0,
            sigma_w_m: 4.0,
            sigma_n_db: 2.0,
        };
        let grf = Grf::with_samples(h, &xs, &ys).expect("positive definite");
        let grid = GridSpec {
            origin_m: [0.0, 0.0],
            resolution_m: 0.5,
            nx: 80,
            ny: 80,
        };
        (s, RadioMap::from_field(&grf, grid))
    })
}

fn planner(seed: u64) -> Rcamp {
    Rcamp::new(
        fixture().0.terrain.clone(),
        RcampConfig {
            seed,
            ..RcampConfig::default()
        },
    )
}

#[test]
fn rcamp_stays_connected_where_the_shortest_path_does_not() {
    let (s, map) = fixture();
    let rc = planner(1);
    let thr = s.connected_above_dbm;
    let plan = rc
        .plan(s.start, s.goal, map, Objective::Rcamp)
        .expect("RCAMP finds a path");
    let base = rc
        .shortest_path(s.start, s.goal)
        .expect("baseline finds a path");
    let rc_min = rc.path_min_rss(&plan.waypoints, map);
    let pp_min = rc.path_min_rss(&base.waypoints, map);
    assert!(rc_min >= thr, "RCAMP predicted minimum {rc_min:.1} dBm");
    assert!(
        pp_min < thr - 5.0,
        "baseline predicted minimum {pp_min:.1} dBm"
    );
    assert!(
        plan.length_m > base.length_m,
        "{} vs {}",
        plan.length_m,
        base.length_m
    );
    assert!(rc.path_free(&plan.waypoints) && rc.path_free(&base.waypoints));
    // It is also connected in the simulated world, not only on the map.
    let true_min = plan
        .waypoints
        .windows(2)
        .flat_map(|w| sample_segment(w[0], w[1], 0.25))
        .map(|p| s.true_rss(p))
        .fold(f64::INFINITY, f64::min);
    assert!(
        true_min >= thr,
        "true minimum along RCAMP {true_min:.1} dBm"
    );
    assert_eq!(plan.waypoints.first(), Some(&s.start));
    assert_eq!(plan.waypoints.last(), Some(&s.goal));
}

#[test]
fn hierarchical_variant_keeps_rss_min() {
    let (s, map) = fixture();
    let rc = planner(2);
    let rss_min = -78.0;
    let plan = rc
        .plan(
            s.start,
            s.goal,
            map,
            Objective::Hierarchical {
                rss_min_dbm: rss_min,
            },
        )
        .expect("path above RSS_min");
    assert!(rc.path_min_rss(&plan.waypoints, map) >= rss_min);
    // Between the planner's check points the bilinear map moves little.
    let fine = plan
        .waypoints
        .windows(2)
        .flat_map(|w| sample_segment(w[0], w[1], 0.01))
        .map(|p| crate::wmg::RssField::predict(map, p).mean_dbm)
        .fold(f64::INFINITY, f64::min);
    assert!(fine >= rss_min - 0.5, "{fine}");
    let too_high = rc.plan(
        s.start,
        s.goal,
        map,
        Objective::Hierarchical { rss_min_dbm: -40.0 },
    );
    assert!(
        matches!(too_high, Err(PlanError::GoalBelowRssMin { .. })),
        "{too_high:?}"
    );
}

#[test]
fn self_repair_reaches_the_closest_place_above_rss_min() {
    let (s, map) = fixture();
    let rc = planner(3);
    let robot = [20.0, 8.0];
    let cfg = RepairConfig::default();
    assert!(
        rc.path_min_rss(&[robot], map) < s.connected_above_dbm,
        "the robot is disconnected"
    );
    let r =
        self_repair(&rc, robot, Some(s.goal), Some(s.start), &[], map, &cfg).expect("repair plan");
    assert_eq!(r.kind, RepairTarget::PredictedAboveRssMin);
    let pr = crate::wmg::RssField::predict(map, r.target);
    assert!(
        pr.mean_dbm - cfg.confidence_sigmas * pr.var_db2.sqrt() >= cfg.rss_min_dbm,
        "{pr:?}"
    );
    assert!(rc.terrain().is_traversable(r.target));
    assert_eq!(r.to_target.waypoints.first(), Some(&robot));
    assert!(dist(*r.to_target.waypoints.last().expect("non-empty"), r.target) < 1e-9);
    assert!(rc.path_free(&r.to_target.waypoints));
    // Closer (by path through the map) than driving back to the start.
    let geo = rc.terrain().geodesic_from(robot);
    let g = rc.terrain().grid();
    let at = |p| {
        g.cell_of(p)
            .map(|(i, j)| geo[g.index(i, j)])
            .expect("inside")
    };
    assert!(
        at(r.target) <= at(s.start),
        "{} vs {}",
        at(r.target),
        at(s.start)
    );
    let to_goal = r
        .to_goal
        .expect("a goal was given")
        .expect("a path to the goal");
    assert_eq!(to_goal.waypoints.last(), Some(&s.goal));
    assert!(rc.path_free(&to_goal.waypoints));
}

#[test]
fn self_repair_falls_back_to_the_ap_then_the_start() {
    let (s, map) = fixture();
    let rc = planner(4);
    let robot = [20.0, 8.0];
    // Nothing is predicted this strong: the known AP, then the start.
    let cfg = RepairConfig {
        rss_min_dbm: -20.0,
        ..RepairConfig::default()
    };
    let ap = s.aps[0].position;
    let r = self_repair(&rc, robot, None, Some(s.start), &[ap], map, &cfg).expect("repair plan");
    assert_eq!(r.kind, RepairTarget::AccessPoint(0));
    assert!(dist(r.target, ap) <= cfg.ap_snap_radius_m);
    assert!(r.to_goal.is_none());
    let r = self_repair(&rc, robot, None, Some(s.start), &[], map, &cfg).expect("repair plan");
    assert_eq!(r.kind, RepairTarget::Start);
    assert_eq!(r.target, s.start);
    // A start the robot has been at without a link is no target: nothing is left.
    assert!(self_repair(&rc, robot, None, None, &[], map, &cfg).is_err());
}

#[test]
fn self_repair_never_targets_where_the_robot_already_is() {
    let (s, map) = fixture();
    let rc = planner(5);
    let cfg = RepairConfig::default();
    // A place the map predicts connected, with the robot on it and no link: the target is
    // elsewhere, at least min_target_distance_m away.
    let robot = self_repair(&rc, [20.0, 8.0], None, Some(s.start), &[], map, &cfg)
        .expect("repair plan")
        .target;
    let r = self_repair(&rc, robot, None, Some(s.start), &[], map, &cfg).expect("repair plan");
    assert!(
        dist(r.target, robot) >= cfg.min_target_distance_m,
        "{:?}",
        r.target
    );
}

#[test]
fn plans_are_deterministic_for_a_seed() {
    let (s, map) = fixture();
    let a = planner(11)
        .plan(s.start, s.goal, map, Objective::Rcamp)
        .expect("path");
    let b = planner(11)
        .plan(s.start, s.goal, map, Objective::Rcamp)
        .expect("path");
    assert_eq!(a, b);
    let c = planner(12)
        .plan(s.start, s.goal, map, Objective::Rcamp)
        .expect("path");
    assert_ne!(a.waypoints, c.waypoints, "the seed drives the child draws");
}

#[test]
fn replanner_follows_map_changes_with_local_plans() {
    let (s, map) = fixture();
    let mut rc = planner(5);
    let mut rp = Replanner::new(s.goal, Objective::Rcamp);
    let first = rp.step(&rc, s.start, map).expect("plans");
    assert_eq!(first.replanned, Some(ReplanReason::NoPlan));
    let window = rc.config().local.window_radius_m;
    assert!(
        first
            .local
            .waypoints
            .iter()
            .all(|p| dist(*p, s.start) <= window + 1e-9)
    );
    assert!(
        rp.step(&rc, s.start, map)
            .expect("plans")
            .replanned
            .is_none()
    );
    // Rubble collapses across the north passage: the global plan must change.
    let global = rp.global().expect("planned").waypoints.clone();
    let blocked = Primitive::Rect {
        min_m: [19.0, 33.0],
        max_m: [21.0, 40.0],
        class: CellClass::Obstacle,
        height_m: None,
        roughness_m: None,
    };
    rc.terrain_mut().apply(&blocked).expect("valid primitive");
    assert!(!rc.path_free(&global), "the wall cuts the old path");
    let step = rp.step(&rc, s.start, map).expect("plans around");
    assert_eq!(step.replanned, Some(ReplanReason::TerrainBlocked));
    assert!(rc.path_free(&rp.global().expect("replanned").waypoints));
}

#[test]
fn bad_starts_and_goals_are_errors() {
    let (s, map) = fixture();
    let rc = planner(6);
    assert!(matches!(
        rc.plan([20.0, 24.0], s.goal, map, Objective::Rcamp),
        Err(PlanError::StartBlocked(_))
    ));
    assert!(matches!(
        rc.plan(s.start, [20.0, 24.0], map, Objective::Rcamp),
        Err(PlanError::GoalBlocked(_))
    ));
    assert!(matches!(
        rc.shortest_path([f64::NAN, 0.0], s.goal),
        Err(PlanError::Invalid(_))
    ));
    let mut tiny = RcampConfig::default();
    tiny.search.max_expansions = 3;
    let starved = Rcamp::new(s.terrain.clone(), tiny).shortest_path(s.start, s.goal);
    assert!(
        matches!(starved, Err(PlanError::NoPath { expansions: 3, .. })),
        "{starved:?}"
    );
}
