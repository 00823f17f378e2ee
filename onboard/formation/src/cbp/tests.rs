//! Tests of the CBP step and run.

use super::*;
use crate::geom::{Pose, pose_distance};
use crate::scene::Scene;
use crate::state::{State, max_formation_error};
use crate::world::{Obstacle, World};

fn scene(obstacles: Vec<Obstacle>) -> Scene {
    let world = World {
        obstacles,
        start: Pose::new(0.0, 0.0, 0.0),
        goal: Pose::new(6.0, 0.0, 0.0),
        formation: World::paper_formation(),
        clearance: 0.5,
    };
    Scene::new(world).expect("valid test world")
}

fn start(scene: &Scene, pose: Pose) -> State {
    State::in_formation(pose, &scene.world().formation)
}

/// Least robot-to-surface distance over a trajectory.
fn min_clearance(scene: &Scene, traj: &[State]) -> f64 {
    traj.iter()
        .flat_map(|s| (0..s.robots()).filter_map(|i| s.robot(i)))
        .map(|p| scene.grid().surface_distance(p))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn formation_keeps_its_shape_without_obstacles() {
    let sc = scene(Vec::new());
    let cfg = CbpConfig {
        horizon_s: 10.0,
        ..CbpConfig::default()
    };
    let target = Pose::new(2.0, 1.0, 0.8);
    let run = run_cbp(
        &mut CbpWorkspace::new(),
        &sc,
        &start(&sc, Pose::new(0.0, 0.0, 0.0)),
        &target,
        &cfg,
    )
    .expect("free space run");
    assert_eq!(run.stop, CbpStop::Reached);
    assert!(pose_distance(&run.reached().expect("state").pose(), &target) <= cfg.reach_tolerance);
    let formation = &sc.world().formation;
    for w in run.trajectory.windows(2) {
        // Speed limits hold, and the formation error stays at the Euler chord error of a turn,
        // ‖d‖(ω dt)²/2 ≈ 7 mm for the outer robots.
        let (a, b) = (w[0].pose(), w[1].pose());
        assert!((b.x - a.x).hypot(b.y - a.y) <= cfg.limits.v_max * cfg.dt * (1.0 + 1e-5));
        assert!(
            hal::angle::wrap(b.theta - a.theta).abs()
                <= cfg.limits.omega_max * cfg.dt * (1.0 + 1e-5)
        );
        assert!(
            max_formation_error(&w[1].q, formation) < 7.5e-3,
            "{}",
            max_formation_error(&w[1].q, formation)
        );
    }
}

#[test]
fn squared_mode_follows_the_formation_loosely() {
    let sc = scene(Vec::new());
    let cfg = CbpConfig {
        horizon_s: 10.0,
        formation: FormationConstraint::Squared,
        ..CbpConfig::default()
    };
    let target = Pose::new(2.0, 1.0, 0.8);
    let run = run_cbp(
        &mut CbpWorkspace::new(),
        &sc,
        &start(&sc, Pose::new(0.0, 0.0, 0.0)),
        &target,
        &cfg,
    )
    .expect("free space run");
    assert_eq!(run.stop, CbpStop::Reached);
    let worst = run
        .trajectory
        .iter()
        .map(|s| max_formation_error(&s.q, &sc.world().formation))
        .fold(0.0, f64::max);
    // Eq. 18 only acts once an error exists, so the robots lag by about one step of motion.
    assert!(worst > 1e-3 && worst < 0.3, "formation error {worst}");
}

#[test]
fn obstacle_straight_ahead_is_passed_with_clearance() {
    // The centre robot heads for the point obstacle; 5 cm off the line breaks the symmetry
    // (an exactly centred obstacle is a saddle where a reactive method stops, see below).
    let sc = scene(vec![Obstacle {
        x: 3.0,
        y: 0.05,
        r: 0.0,
    }]);
    let from = start(&sc, Pose::new(0.0, 0.0, 0.0));
    let target = Pose::new(6.0, 0.0, 0.0);
    let straight = State::in_formation(Pose::new(3.0, 0.0, 0.0), &sc.world().formation);
    assert!(
        sc.state_collision(&straight.q).is_some(),
        "the straight line must collide"
    );
    let cfg = CbpConfig {
        horizon_s: 30.0,
        ..CbpConfig::default()
    };
    let run = run_cbp(&mut CbpWorkspace::new(), &sc, &from, &target, &cfg).expect("run");
    assert_eq!(run.stop, CbpStop::Reached);
    let c = min_clearance(&sc, &run.trajectory);
    assert!(
        (0.5..0.6).contains(&c),
        "min clearance {c}: kept, and the obstacle was actually met"
    );
}

#[test]
fn centred_obstacle_stalls_and_blocked_start_makes_no_progress() {
    let sc = scene(vec![Obstacle {
        x: 0.8,
        y: 0.0,
        r: 0.0,
    }]);
    let target = Pose::new(5.0, 0.0, 0.0);
    let cfg = CbpConfig::default();
    let run = run_cbp(
        &mut CbpWorkspace::new(),
        &sc,
        &start(&sc, Pose::new(0.0, 0.0, 0.0)),
        &target,
        &cfg,
    )
    .expect("some progress before the obstacle");
    assert_eq!(run.stop, CbpStop::Stalled);
    assert!(min_clearance(&sc, &run.trajectory) >= 0.5);
    let blocked = start(&sc, Pose::new(0.295, 0.0, 0.0));
    match run_cbp(&mut CbpWorkspace::new(), &sc, &blocked, &target, &cfg) {
        Err(CbpFailure::NoProgress { moved, .. }) => assert!(moved < cfg.min_progress),
        other => panic!("expected no progress, got {other:?}"),
    }
}

#[test]
fn infeasible_qp_is_reported() {
    // A robot 5 cm from an obstacle centre would have to leave at 12 m/s to satisfy
    // ḟ ≥ −k f; the speed limit forbids it.
    let sc = scene(vec![Obstacle {
        x: 10.0,
        y: 10.0,
        r: 0.0,
    }]);
    let deep = start(&sc, Pose::new(10.05, 10.0, 0.0));
    let err = run_cbp(
        &mut CbpWorkspace::new(),
        &sc,
        &deep,
        &Pose::new(0.0, 0.0, 0.0),
        &CbpConfig::default(),
    )
    .expect_err("infeasible");
    match err {
        CbpFailure::Qp {
            step: 0,
            source: QpError::NotSolved { status, .. },
        } => {
            assert!(status.contains("Infeasible"), "{status}");
        }
        other => panic!("expected an infeasible QP, got {other}"),
    }
}

#[test]
fn range_rule_leaves_the_solution_unchanged() {
    let obstacles: Vec<Obstacle> = (0..120)
        .map(|k| {
            let t = f64::from(k);
            Obstacle {
                x: 2.0 + (t * 2.39).sin() * 6.0,
                y: (t * 1.13).cos() * 6.0,
                r: 0.0,
            }
        })
        .filter(|o| {
            World::paper_formation().iter().all(|d| {
                (o.x - d.x).hypot(o.y - d.y) > 0.6 && (o.x - 6.0 - d.x).hypot(o.y - d.y) > 0.6
            })
        })
        .collect();
    let sc = scene(obstacles);
    let target = Pose::new(6.0, 1.0, 0.5);
    let (mut ws_a, mut ws_b) = (CbpWorkspace::new(), CbpWorkspace::new());
    let mut q = start(&sc, Pose::new(0.0, 0.0, 0.0)).q;
    let all = CbpConfig {
        range_rule: false,
        ..CbpConfig::default()
    };
    let ranged = CbpConfig::default();
    let mut saw_reduction = false;
    for _ in 0..15 {
        let a = cbp_step(&mut ws_a, &sc, &q, &target, &ranged).expect("ranged step");
        saw_reduction |= a.obstacles_in_range < 5 * sc.world().obstacles.len();
        let ua = a.u.to_vec();
        let ub = cbp_step(&mut ws_b, &sc, &q, &target, &all)
            .expect("full step")
            .u
            .to_vec();
        let diff = ua
            .iter()
            .zip(&ub)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-4, "inputs differ by {diff}");
        for (x, u) in q.iter_mut().zip(&ua) {
            *x += ranged.dt * u;
        }
    }
    assert!(saw_reduction);
}

#[test]
fn workspace_keeps_its_solver_across_steps() {
    let sc = scene(vec![
        Obstacle {
            x: 3.0,
            y: 0.3,
            r: 0.2,
        },
        Obstacle {
            x: 4.0,
            y: -1.5,
            r: 0.0,
        },
    ]);
    let mut ws = CbpWorkspace::new();
    let cfg = CbpConfig {
        horizon_s: 20.0,
        ..CbpConfig::default()
    };
    let run = run_cbp(
        &mut ws,
        &sc,
        &start(&sc, Pose::new(0.0, 0.0, 0.0)),
        &Pose::new(6.0, 0.0, 0.0),
        &cfg,
    );
    assert!(run.is_ok());
    assert!(ws.solves() > 20);
    assert!(
        ws.rebuilds() <= 3,
        "rebuilt {} times in {} steps",
        ws.rebuilds(),
        ws.solves()
    );
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let sc = scene(Vec::new());
    let mut ws = CbpWorkspace::new();
    let target = Pose::new(1.0, 0.0, 0.0);
    let cfg = CbpConfig::default();
    assert!(matches!(
        cbp_step(&mut ws, &sc, &[0.0; 4], &target, &cfg),
        Err(QpError::BadInput(_))
    ));
    let mut q = start(&sc, Pose::new(0.0, 0.0, 0.0)).q;
    q[4] = f64::NAN;
    assert!(matches!(
        cbp_step(&mut ws, &sc, &q, &target, &cfg),
        Err(QpError::BadInput(_))
    ));
    let bad = CbpConfig { dt: -1.0, ..cfg };
    let q = start(&sc, Pose::new(0.0, 0.0, 0.0)).q;
    let err = cbp_step(&mut ws, &sc, &q, &target, &bad).expect_err("bad dt");
    assert!(err.to_string().contains("dt"), "{err}");
    let hot = CbpConfig {
        k_obstacle: 10.0,
        ..cfg
    };
    assert!(hot.validate().is_err());
}
