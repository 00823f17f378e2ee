//! Behaviour of the UGV tasks through the task graph, one cycle at a time.

use hal::base::{Odometry, VelocityCommand};
use hal::{ErrorKind, Reading};
use ipc::{Plan, PlanRequest, Point2, Pong, RobotState, SafeReason, plan_status};
use runtime::LoopHealth;
use runtime::bench::TaskBench;
use settings::mission::Goal;

use crate::AnyTask;

/// The UGV graph of the tests: ugv.toml's tasks with short timeouts.
const GRAPH: &str = r#"
    [[tasks]]
    name = "state_estimator"
    kind = "state_estimator"
    budget_us = 0
    inputs = { odometry = "base.odometry" }
    config = { odometry_timeout_s = 0.03 }

    [[tasks]]
    name = "plan_client"
    kind = "plan_client"
    budget_us = 0
    inputs = { estimate = "state_estimator.estimate", plan = "ipc.plan", pong = "ipc.planner_pong" }
    config = { planner_timeout_s = 0.5, ping_period_s = 0.1 }

    [[tasks]]
    name = "path_follower"
    kind = "path_follower"
    budget_us = 0
    inputs = { estimate = "state_estimator.estimate", plan = "plan_client.plan" }
    config = { lookahead_m = 0.6 }

    [[tasks]]
    name = "safety"
    kind = "ugv_safety"
    budget_us = 0
    inputs = { estimate = "state_estimator.estimate", plan = "plan_client.status", command = "path_follower.command", health = "loop.health", base_fault = "base.fault" }
    config = { overrun_limit = 3 }

    [[tasks]]
    name = "robot_state"
    kind = "ugv_state"
    budget_us = 0
    inputs = { estimate = "state_estimator.estimate", plan = "plan_client.status", safety = "safety.reasons" }
"#;

pub(crate) fn robot() -> settings::RobotConfig {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/robots/ugv.toml");
    let text = std::fs::read_to_string(&path).expect("robot file");
    let mut r: settings::RobotConfig = settings::parse_toml(&path, &text).expect("parses");
    r.limits.max_linear_mps = 1.0;
    r.limits.max_angular_radps = 1.0;
    r.limits.max_linear_accel_mps2 = 1.0;
    r.limits.max_angular_accel_radps2 = 2.0;
    r
}

/// What a cycle gave out.
struct Out {
    command: VelocityCommand,
    state: RobotState,
    request: Option<PlanRequest>,
    ping: Option<ipc::Ping>,
}

struct Bench {
    b: TaskBench<AnyTask>,
    x: f64,
}

impl Bench {
    fn new() -> Self {
        let robot = robot();
        let goals = [Goal {
            x: 5.0,
            y: 0.0,
            tolerance_m: 0.3,
        }];
        let ctx = runtime::BuildContext {
            robot: &robot,
            mission: None,
            goals: &goals,
            period_ns: 10_000_000,
        };
        Self {
            b: TaskBench::new(GRAPH, &ctx).expect("builds"),
            x: 0.0,
        }
    }

    /// One cycle with fresh odometry at `x`, no messages, then `f`'s changes.
    fn step(&mut self, f: impl FnOnce(&mut TaskBench<AnyTask>)) -> Out {
        let now = self.b.now();
        let odo = Odometry {
            x_m: self.x,
            ..Odometry::default()
        };
        self.b.set("base.odometry", Reading::fresh(odo, now));
        self.b.set::<Option<Plan>>("ipc.plan", None);
        self.b.set::<Option<Pong>>("ipc.planner_pong", None);
        self.b.set("loop.health", LoopHealth::default());
        self.b.set::<Option<ErrorKind>>("base.fault", None);
        f(&mut self.b);
        self.b.step();
        Out {
            command: self.b.get("safety.command"),
            state: self
                .b
                .get::<Option<RobotState>>("robot_state.state")
                .expect("state every cycle"),
            request: self.b.get("plan_client.request"),
            ping: self.b.get("plan_client.ping"),
        }
    }

    fn straight_plan(seq: u64) -> Plan {
        let mut p = Plan {
            request_seq: seq,
            plan_seq: seq,
            status: plan_status::OK,
            len: 2,
            ..Plan::default()
        };
        p.waypoints[0] = Point2 { x: 0.0, y: 0.0 };
        p.waypoints[1] = Point2 { x: 5.0, y: 0.0 };
        p
    }
}

fn pong(seq: u64) -> Option<Pong> {
    Some(Pong {
        seq,
        stamp_ns: 0,
        map_epoch: 0,
    })
}

fn has(state: &RobotState, r: SafeReason) -> bool {
    state.safe_state & r.bit() != 0
}

#[test]
fn requests_a_plan_then_drives_along_it() {
    let mut b = Bench::new();
    let first = b.step(|_| {});
    let req = first.request.expect("asks for a plan at once");
    assert_eq!((req.goal.x, req.goal.y), (5.0, 0.0));
    assert!(first.ping.is_some());
    assert_eq!(first.command, VelocityCommand::STOP);
    let mut v = 0.0;
    for k in 0..50 {
        let out = b.step(|t| {
            if k == 0 {
                t.set("ipc.plan", Some(Bench::straight_plan(req.seq)));
            }
            if k % 10 == 0 {
                t.set("ipc.planner_pong", pong(k / 10 + 1));
            }
        });
        assert_eq!(out.state.safe_state, 0);
        assert!(
            out.command.linear_mps >= v - 1e-12,
            "accelerates monotonically"
        );
        v = out.command.linear_mps;
        assert!(
            out.command.angular_radps.abs() < 1e-9,
            "straight path, straight drive"
        );
    }
    // 0.5 s at 1 m/s² from rest.
    assert!((v - 0.49).abs() < 0.02, "v = {v}");
}

#[test]
fn planner_silence_enters_and_an_answer_leaves_the_safe_state() {
    let mut b = Bench::new();
    let req = b.step(|_| {}).request.expect("request");
    b.step(|t| t.set("ipc.plan", Some(Bench::straight_plan(req.seq))));
    let mut entered = None;
    for k in 0..80 {
        let out = b.step(|_| {});
        if has(&out.state, SafeReason::PlannerLost) && entered.is_none() {
            entered = Some(k);
            assert_eq!(out.command, VelocityCommand::STOP);
        }
    }
    // Lost after the 0.5 s timeout (50 cycles of 10 ms), not before.
    let k = entered.expect("planner loss detected");
    assert!((47..=52).contains(&k), "entered at cycle {k}");
    let out = b.step(|t| t.set("ipc.planner_pong", pong(1)));
    assert!(!has(&out.state, SafeReason::PlannerLost));
    // It may have restarted: the client asks again at once.
    assert!(
        out.request.is_some(),
        "re-requests after the planner returns"
    );
}

#[test]
fn stale_odometry_repeated_overruns_and_a_base_fault_stop_the_base() {
    let mut b = Bench::new();
    b.step(|_| {});
    let failed = Reading::failed(Odometry::default(), ErrorKind::Timeout, 0);
    for _ in 0..4 {
        b.step(|t| t.set("base.odometry", failed));
    }
    let out = b.step(|t| t.set("base.odometry", failed));
    assert!(has(&out.state, SafeReason::Odometry));
    let out = b.step(|t| {
        t.set(
            "loop.health",
            LoopHealth {
                overrun_streak: 3,
                faulted_tasks: 0,
            },
        )
    });
    assert!(has(&out.state, SafeReason::Overrun));
    assert_eq!(out.command, VelocityCommand::STOP);
    let out = b.step(|t| t.set("base.fault", Some(ErrorKind::Disconnected)));
    assert!(has(&out.state, SafeReason::DeviceFault));
    let out = b.step(|t| {
        t.set(
            "loop.health",
            LoopHealth {
                overrun_streak: 0,
                faulted_tasks: 1,
            },
        )
    });
    assert!(has(&out.state, SafeReason::TaskFault));
}

#[test]
fn no_path_holds_the_base_and_asks_again_later() {
    let mut b = Bench::new();
    let req = b.step(|_| {}).request.expect("request");
    let out = b.step(|t| {
        t.set(
            "ipc.plan",
            Some(Plan {
                request_seq: req.seq,
                plan_seq: 1,
                status: plan_status::NO_PATH,
                ..Plan::default()
            }),
        )
    });
    assert!(has(&out.state, SafeReason::NoPath));
    let mut asked = 0;
    for k in 0..250 {
        let out = b.step(|t| {
            if k % 10 == 0 {
                t.set("ipc.planner_pong", pong(k / 10 + 1));
            }
        });
        asked += out.request.is_some() as u32;
    }
    assert_eq!(asked, 1, "one retry in 2.5 s (retry period 2 s)");
}

#[test]
fn reaching_the_goal_completes_the_mission_and_stops() {
    let mut b = Bench::new();
    let req = b.step(|_| {}).request.expect("request");
    b.step(|t| t.set("ipc.plan", Some(Bench::straight_plan(req.seq))));
    b.x = 4.9;
    let out = b.step(|t| t.set("ipc.planner_pong", pong(1)));
    assert_eq!(out.state.mission_complete, 1);
    assert_eq!(out.command, VelocityCommand::STOP);
    assert!(
        b.b.events()
            .iter()
            .any(|e| matches!(e.kind, runtime::EventKind::GoalReached { index: 0 }))
    );
}

#[test]
fn a_stale_answer_to_an_old_request_is_ignored() {
    let mut b = Bench::new();
    let req = b.step(|_| {}).request.expect("request");
    let out = b.step(|t| t.set("ipc.plan", Some(Bench::straight_plan(req.seq + 7))));
    assert_eq!(
        out.command,
        VelocityCommand::STOP,
        "no plan accepted, no motion"
    );
}

#[test]
fn more_goals_than_any_fixed_capacity_are_all_driven_to() {
    // The old controller kept 16 goals and dropped the rest silently.
    let robot = robot();
    let goals: Vec<Goal> = (0..40)
        .map(|i| Goal {
            x: i as f64,
            y: 0.0,
            tolerance_m: 0.3,
        })
        .collect();
    let ctx = runtime::BuildContext {
        robot: &robot,
        mission: None,
        goals: &goals,
        period_ns: 10_000_000,
    };
    let mut b = TaskBench::<AnyTask>::new(GRAPH, &ctx).expect("builds");
    for i in 0..40 {
        let now = b.now();
        let odo = Odometry {
            x_m: i as f64,
            ..Odometry::default()
        };
        b.set("base.odometry", Reading::fresh(odo, now));
        b.set::<Option<Pong>>("ipc.planner_pong", None);
        b.set::<Option<Plan>>("ipc.plan", None);
        b.set("loop.health", LoopHealth::default());
        b.set::<Option<ErrorKind>>("base.fault", None);
        b.step();
    }
    let s: ipc::RobotState = b
        .get::<Option<RobotState>>("robot_state.state")
        .expect("state");
    assert_eq!((s.goal_index, s.mission_complete), (40, 1));
}

#[test]
fn a_bad_section_names_its_key() {
    let robot = robot();
    let ctx = runtime::BuildContext {
        robot: &robot,
        mission: None,
        goals: &[],
        period_ns: 10_000_000,
    };
    let bad = GRAPH.replace("ping_period_s = 0.1", "ping_period_s = 0.9");
    let e = TaskBench::<AnyTask>::new(&bad, &ctx)
        .err()
        .expect("refused");
    assert_eq!(e.key, "graph.tasks.plan_client.config.ping_period_s");
    let bad = GRAPH.replace("lookahead_m = 0.6", "look_ahead = 0.6");
    let e = TaskBench::<AnyTask>::new(&bad, &ctx)
        .err()
        .expect("refused");
    assert!(e.key.starts_with("graph.tasks.path_follower.config"), "{e}");
    assert!(e.reason.contains("look_ahead"), "{e}");
    // The limits are the robot's ([limits]); a task's section that sets its own is refused,
    // not silently overwritten.
    let bad = GRAPH.replace(
        "lookahead_m = 0.6",
        "lookahead_m = 0.6, max_linear_mps = 3.0",
    );
    let e = TaskBench::<AnyTask>::new(&bad, &ctx)
        .err()
        .expect("refused");
    assert!(e.key.starts_with("graph.tasks.path_follower.config"), "{e}");
    assert!(e.reason.contains("max_linear_mps"), "{e}");
}
