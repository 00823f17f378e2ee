//! Tests of the planners.

use super::*;
use crate::geom::pose_distance;
use crate::state::State;
use crate::world::{Obstacle, random_world};

/// Checks a successful plan against the world by brute force: every state of the path keeps the
/// clearance for every robot, consecutive states respect the speed limits at the 0.2 s step,
/// and the path runs from the start to within the tolerance of the goal.
fn check_path(world: &World, cfg: &PlanConfig, r: &PlanResult) {
    assert!(r.success);
    assert!(r.clearance_ok, "{:?}", r.min_clearance);
    let first = r.path.first().expect("path");
    let last = r.path.last().expect("path");
    assert_eq!(first, &State::in_formation(world.start, &world.formation));
    assert!(pose_distance(&last.pose(), &world.goal) <= cfg.goal_tolerance);
    let lim = cfg.cbp.limits;
    let dt = cfg.cbp.dt;
    let mut least = f64::INFINITY;
    for (k, s) in r.path.iter().enumerate() {
        for i in 0..s.robots() {
            let p = s.robot(i).expect("robot");
            for o in &world.obstacles {
                let d = (p[0] - o.x).hypot(p[1] - o.y) - o.r;
                assert!(
                    d >= world.clearance,
                    "state {k} robot {i}: {d} m from an obstacle surface"
                );
                least = least.min(d);
            }
        }
        if k > 0 {
            let (a, b) = (r.path[k - 1].pose(), s.pose());
            // The bidirectional meeting point may jump by up to the goal tolerance.
            let slack = cfg.goal_tolerance;
            assert!(
                (b.x - a.x).hypot(b.y - a.y) <= lim.v_max * dt + slack,
                "step {k} too long"
            );
            assert!(
                hal::angle::wrap(b.theta - a.theta).abs() <= lim.omega_max * dt + slack,
                "turn {k} too fast"
            );
        }
    }
    for (i, c) in r.min_clearance.iter().enumerate() {
        assert!(*c >= world.clearance, "robot {i}: {c}");
    }
    if !world.obstacles.is_empty() {
        let reported = r
            .min_clearance
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        assert!((reported - least).abs() < 1e-12);
    }
}

#[test]
fn random_50_obstacle_world_is_solved_by_both_methods() {
    let world = random_world(50, 4242).expect("world");
    for method in [Method::Li, Method::Cbp] {
        let cfg = PlanConfig {
            method,
            seed: 7,
            ..PlanConfig::default()
        };
        let r = plan(&world, &cfg).expect("plan");
        check_path(&world, &cfg, &r);
        assert!(r.nodes >= 2 && r.nodes <= r.iterations + 1);
        assert_eq!(r.trees.len(), 1);
        assert_eq!(r.trees[0].poses.len(), r.nodes);
        if method == Method::Cbp {
            assert!(r.cbp_runs > 0, "a 50-obstacle world needs CBP somewhere");
        } else {
            assert_eq!(r.qp_solves, 0);
        }
    }
}

#[test]
fn same_seed_gives_the_same_result() {
    let world = random_world(40, 9).expect("world");
    for method in [Method::Li, Method::Cbp] {
        let cfg = PlanConfig {
            method,
            seed: 3,
            ..PlanConfig::default()
        };
        let a = plan(&world, &cfg).expect("plan");
        let b = plan(&world, &cfg).expect("plan");
        assert_eq!(
            (a.nodes, a.iterations, &a.path, &a.trees),
            (b.nodes, b.iterations, &b.path, &b.trees)
        );
        let c = plan(&world, &PlanConfig { seed: 4, ..cfg }).expect("plan");
        assert_ne!(a.trees, c.trees, "another seed should grow another tree");
    }
}

#[test]
fn bidirectional_and_star_variants_find_valid_paths() {
    let world = random_world(30, 77).expect("world");
    for variant in [Variant::BiRrt, Variant::RrtStar] {
        for method in [Method::Li, Method::Cbp] {
            let cfg = PlanConfig {
                method,
                variant,
                seed: 11,
                ..PlanConfig::default()
            };
            let r = plan(&world, &cfg).expect("plan");
            check_path(&world, &cfg, &r);
            assert_eq!(r.variant, variant);
            assert_eq!(r.trees.len(), if variant == Variant::BiRrt { 2 } else { 1 });
        }
    }
}

#[test]
fn property_paths_are_valid_over_many_seeds() {
    for seed in 0..6u64 {
        let world = random_world(20 + 10 * seed as usize, 500 + seed).expect("world");
        for method in [Method::Li, Method::Cbp] {
            let cfg = PlanConfig {
                method,
                seed,
                max_nodes: 50_000,
                ..PlanConfig::default()
            };
            let r = plan(&world, &cfg).expect("plan");
            if r.success {
                check_path(&world, &cfg, &r);
            } else {
                assert!(r.path.is_empty() && r.iterations == cfg.max_nodes);
            }
            assert!(
                r.success || seed > 3,
                "seed {seed} {method:?} should be easy"
            );
        }
    }
}

#[test]
fn enclosed_goal_fails_within_the_budget() {
    // A ring of obstacles 3 m around the goal, 0.3 m apart: no robot can pass.
    let goal = crate::geom::Pose::new(10.0, 10.0, 0.0);
    let obstacles = (0..63)
        .map(|k| {
            let a = f64::from(k) * std::f64::consts::TAU / 63.0;
            Obstacle {
                x: goal.x + 3.0 * a.cos(),
                y: goal.y + 3.0 * a.sin(),
                r: 0.0,
            }
        })
        .collect();
    let world = World {
        obstacles,
        start: crate::geom::Pose::new(-10.0, -10.0, 0.0),
        goal,
        formation: World::paper_formation(),
        clearance: 0.5,
    };
    for method in [Method::Li, Method::Cbp] {
        let cfg = PlanConfig {
            method,
            max_nodes: 400,
            ..PlanConfig::default()
        };
        let r = plan(&world, &cfg).expect("plan");
        assert!(!r.success && r.path.is_empty() && !r.clearance_ok);
        assert_eq!(r.iterations, 400);
        assert!(r.nodes <= 401);
    }
}

#[test]
fn invalid_inputs_are_errors() {
    let mut world = random_world(0, 1).expect("world");
    world.clearance = -1.0;
    assert!(matches!(
        plan(&world, &PlanConfig::default()),
        Err(PlanError::World(_))
    ));
    let world = random_world(0, 1).expect("world");
    let cfg = PlanConfig {
        goal_tolerance: 0.0,
        ..PlanConfig::default()
    };
    assert!(matches!(plan(&world, &cfg), Err(PlanError::Config(_))));
}
