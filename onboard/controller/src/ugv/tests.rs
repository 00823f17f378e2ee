//! Behaviour of the UGV tasks, one cycle at a time.

use hal::base::Odometry;
use hal::{ErrorKind, Reading};
use ipc::{Plan, Point2, Pong, plan_status, safe_reason};

use super::*;
use crate::events::EventBuffer;
use crate::runtime::LoopStats;

struct Still;
impl Stopwatch for Still {
    fn now_ns(&self) -> u64 {
        0
    }
}

fn config() -> UgvTaskConfig {
    UgvTaskConfig {
        period_ns: 10_000_000,
        max_linear_mps: 1.0,
        max_angular_radps: 1.0,
        max_linear_accel_mps2: 1.0,
        max_angular_accel_radps2: 2.0,
        lookahead_m: 0.6,
        odometry_timeout_ns: 30_000_000,
        planner_timeout_ns: 500_000_000,
        ping_period_ns: 100_000_000,
        overrun_limit: 3,
        budgets_ns: [0; 5],
        goals: vec![GoalSpec {
            x: 5.0,
            y: 0.0,
            tolerance_m: 0.3,
        }],
        radio: None,
    }
}

struct Bench {
    tasks: UgvTasks,
    out: UgvOutputs,
    events: EventBuffer,
    stats: LoopStats,
    now: u64,
    x: f64,
}

impl Bench {
    fn new() -> Self {
        Self {
            tasks: UgvTasks::new(&config()),
            out: UgvOutputs::default(),
            events: EventBuffer::default(),
            stats: LoopStats::default(),
            now: 0,
            x: 0.0,
        }
    }

    fn step(&mut self, f: impl FnOnce(&mut UgvInputs)) -> UgvOutputs {
        let mut i = UgvInputs {
            now_ns: self.now,
            odometry: Reading::fresh(
                Odometry {
                    x_m: self.x,
                    ..Odometry::default()
                },
                self.now,
            ),
            ..UgvInputs::default()
        };
        f(&mut i);
        self.tasks
            .process(&i, &mut self.out, &mut self.events, &mut self.stats, &Still);
        self.now += 10_000_000;
        self.out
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

#[test]
fn requests_a_plan_then_drives_along_it() {
    let mut b = Bench::new();
    let first = b.step(|_| {});
    let req = first.plan_request.expect("asks for a plan at once");
    assert_eq!((req.goal.x, req.goal.y), (5.0, 0.0));
    assert!(first.ping.is_some());
    assert_eq!(first.command, hal::base::VelocityCommand::STOP);
    let mut v = 0.0;
    for k in 0..50 {
        let out = b.step(|i| {
            if k == 0 {
                i.plan = Some(Bench::straight_plan(req.seq));
            }
            if k % 10 == 0 {
                i.pong = Some(Pong {
                    seq: k / 10 + 1,
                    stamp_ns: 0,
                    map_epoch: 0,
                });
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
    let req = b.step(|_| {}).plan_request.expect("request");
    b.step(|i| i.plan = Some(Bench::straight_plan(req.seq)));
    let mut entered = None;
    for k in 0..80 {
        let out = b.step(|_| {});
        if out.state.safe_state & safe_reason::PLANNER_LOST != 0 && entered.is_none() {
            entered = Some(k);
            assert_eq!(out.command, hal::base::VelocityCommand::STOP);
        }
    }
    // Lost after the 0.5 s timeout (50 cycles of 10 ms), not before.
    let k = entered.expect("planner loss detected");
    assert!((47..=52).contains(&k), "entered at cycle {k}");
    let out = b.step(|i| {
        i.pong = Some(Pong {
            seq: 1,
            stamp_ns: 0,
            map_epoch: 0,
        })
    });
    assert_eq!(out.state.safe_state & safe_reason::PLANNER_LOST, 0);
    // It may have restarted: the client asks again at once.
    assert!(
        out.plan_request.is_some(),
        "re-requests after the planner returns"
    );
}

#[test]
fn stale_odometry_and_repeated_overruns_stop_the_base() {
    let mut b = Bench::new();
    b.step(|_| {});
    for _ in 0..4 {
        b.step(|i| i.odometry = Reading::failed(Odometry::default(), ErrorKind::Timeout, 0));
    }
    let out = b.step(|i| i.odometry = Reading::failed(Odometry::default(), ErrorKind::Timeout, 0));
    assert_ne!(out.state.safe_state & safe_reason::ODOMETRY, 0);
    let out = b.step(|i| i.overrun_streak = 3);
    assert_ne!(out.state.safe_state & safe_reason::OVERRUN, 0);
    assert_eq!(out.command, hal::base::VelocityCommand::STOP);
    let out = b.step(|i| i.base_fault = Some(ErrorKind::Disconnected));
    assert_ne!(out.state.safe_state & safe_reason::BASE_FAULT, 0);
}

#[test]
fn no_path_holds_the_base_and_asks_again_later() {
    let mut b = Bench::new();
    let req = b.step(|_| {}).plan_request.expect("request");
    let out = b.step(|i| {
        i.plan = Some(Plan {
            request_seq: req.seq,
            plan_seq: 1,
            status: plan_status::NO_PATH,
            ..Plan::default()
        })
    });
    assert_ne!(out.state.safe_state & safe_reason::NO_PATH, 0);
    let mut asked = 0;
    for k in 0..250 {
        let out = b.step(|i| {
            if k % 10 == 0 {
                i.pong = Some(Pong {
                    seq: k / 10 + 1,
                    stamp_ns: 0,
                    map_epoch: 0,
                });
            }
        });
        asked += out.plan_request.is_some() as u32;
    }
    assert_eq!(asked, 1, "one retry in 2.5 s (retry period 2 s)");
}

#[test]
fn reaching_the_goal_completes_the_mission_and_stops() {
    let mut b = Bench::new();
    let req = b.step(|_| {}).plan_request.expect("request");
    b.step(|i| i.plan = Some(Bench::straight_plan(req.seq)));
    b.x = 4.9;
    let out = b.step(|i| {
        i.pong = Some(Pong {
            seq: 1,
            stamp_ns: 0,
            map_epoch: 0,
        })
    });
    assert_eq!(out.state.mission_complete, 1);
    assert_eq!(out.command, hal::base::VelocityCommand::STOP);
    assert!(
        b.events
            .as_slice()
            .iter()
            .any(|e| matches!(e, crate::events::LoopEvent::GoalReached { index: 0, .. }))
    );
}

#[test]
fn a_stale_answer_to_an_old_request_is_ignored() {
    let mut b = Bench::new();
    let req = b.step(|_| {}).plan_request.expect("request");
    let out = b.step(|i| i.plan = Some(Bench::straight_plan(req.seq + 7)));
    assert_eq!(
        out.command,
        hal::base::VelocityCommand::STOP,
        "no plan accepted, no motion"
    );
}
