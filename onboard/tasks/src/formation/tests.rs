//! The formation's trajectory, feed and tasks.

use std::collections::BTreeMap;

use hal::point::PointState;
use hal::{Reading, Status};
use ipc::{FormationPlan, FormationState, SafeReason, SafeReasons, formation_status};
use runtime::bench::{StepClock, TaskBench};
use runtime::{ControlLoop, GraphBuilder};

use super::feed::FEED_CAPACITY;
use super::trajectory::{Knots, generate, knots, slot};
use super::*;
use crate::AnyTask;

const PERIOD: f64 = 0.01;

fn limits() -> SetpointLimits {
    SetpointLimits {
        max_velocity_mps: 0.9,
        max_acceleration_mps2: 0.8,
        max_jerk_mps3: 2.0,
    }
}

fn offsets() -> Vec<[f64; 2]> {
    vec![
        [0.0, 0.0],
        [1.0, 1.0],
        [-1.0, 1.0],
        [-1.0, -1.0],
        [1.0, -1.0],
    ]
}

/// A straight, then turning, timed path with a smooth speed profile (what the planner sends).
fn plan(seq: u64) -> FormationPlan {
    let mut p = FormationPlan {
        request_seq: seq,
        plan_seq: 1,
        dt_s: 0.2,
        status: formation_status::OK,
        ..FormationPlan::default()
    };
    let n = 120;
    let (mut x, mut th) = (0.0, 0.0);
    for k in 0..n {
        let t = 0.2 * k as f64;
        // Speed ramps 0 -> 0.4 m/s in 4 s and back down over the last 4 s.
        let total = 0.2 * (n - 1) as f64;
        let v = (0.1 * t).min(0.4).min(0.1 * (total - t)).max(0.0);
        if k > 0 {
            x += v * 0.2;
            th += 0.02 * v;
        }
        p.states[k] = FormationState {
            t_s: t,
            x,
            y: 0.0,
            theta: th,
        };
    }
    p.len = n as u32;
    p
}

fn frames_of(k: &Knots) -> Vec<SetpointFrame> {
    let mut v = Vec::new();
    generate(k, PERIOD, &limits(), |f| {
        v.push(f);
        true
    })
    .expect("ruckig");
    v
}

#[test]
fn setpoints_pass_every_knot_on_schedule_within_the_limits() {
    let path = TimedPath::from_plan(&plan(1));
    let k = knots(&path, &offsets(), &limits());
    let frames = frames_of(&k);
    let last = frames.last().expect("frames");
    assert!(last.last);
    // 23.8 s of plan at 100 Hz: one frame per period plus the final one, and a few more for the
    // stretched first and last segments (they start and end at rest, where the central
    // differences of the knots ask a little more than the jerk limit gives in 0.2 s).
    assert!((2381..2390).contains(&frames.len()), "{}", frames.len());
    let lag_max = frames.iter().map(|f| f.schedule_lag_s).fold(0.0, f64::max);
    assert!(lag_max < 0.08, "lag {lag_max}");
    let mid = &frames[1200];
    assert!(
        mid.schedule_lag_s.abs() < 1e-6,
        "lag made up: {}",
        mid.schedule_lag_s
    );
    let l = limits();
    for f in &frames {
        let t = f.index as f64 * PERIOD;
        for (i, d) in offsets().iter().enumerate() {
            let s = &f.setpoints[i];
            for ax in 0..2 {
                assert!(s.v[ax].abs() <= l.max_velocity_mps + 1e-9);
                assert!(s.a[ax].abs() <= l.max_acceleration_mps2 + 1e-9);
            }
            // Close to the slot on the linearly interpolated plan at the same time.
            let want = path.slot_at(t, *d).expect("slot");
            let e = (s.p[0] - want[0]).hypot(s.p[1] - want[1]);
            assert!(e < 1e-2, "frame {} robot {i}: {e} m from the slot", f.index);
        }
    }
    // Exactly at the knots (every 20 frames) once on schedule.
    for f in frames.iter().step_by(20).skip(35).take(60) {
        assert!(
            f.schedule_lag_s.abs() < 1e-6,
            "frame {} lag {}",
            f.index,
            f.schedule_lag_s
        );
        let kk = (f.index / 20) as usize;
        let want = slot(path.poses[kk], offsets()[3]);
        let got = f.setpoints[3].p;
        assert!((got[0] - want[0]).hypot(got[1] - want[1]) < 1e-6);
    }
}

#[test]
fn a_corner_stretches_the_segment_for_every_robot_together() {
    // 1 m/s of slot speed needs more than the 0.8 m/s² available from rest in 0.2 s.
    let mut p = plan(1);
    p.states[1].x = 0.2;
    for s in p.states[2..p.len as usize].iter_mut() {
        s.x += 0.2;
    }
    let path = TimedPath::from_plan(&p);
    let k = knots(&path, &offsets(), &limits());
    let frames = frames_of(&k);
    let last = frames.last().expect("frames");
    assert!(last.schedule_lag_s > 0.05, "lag {}", last.schedule_lag_s);
    // The formation keeps its shape at the stretched knot: offsets relative to robot 0.
    let f = &frames[frames.len() / 2];
    let (a, b) = (f.setpoints[0].p, f.setpoints[1].p);
    let want = slot(
        [a[0], a[1], path.pose_at(f.path_time_s).expect("pose")[2]],
        [1.0, 1.0],
    );
    assert!((b[0] - want[0]).hypot(b[1] - want[1]) < 0.02);
}

#[test]
fn the_feed_thread_streams_the_frames_and_rejects_bad_plans() {
    let cfg = FeedConfig {
        period_s: PERIOD,
        offsets: offsets(),
        limits: limits(),
        request_seq: 7,
        member: None,
    };
    // The first plan answers another request and is ignored.
    let script = vec![plan(7), plan(3)];
    let mut lp = feed_loop(cfg.clone(), script);
    let feed = lp.endpoint::<SetpointFeed>("trajectory").expect("feed");
    assert!(feed.wait_ready(std::time::Duration::from_secs(10)));
    let mut n = 0u64;
    let start = std::time::Instant::now();
    loop {
        match feed.pop() {
            Some(f) => {
                assert_eq!(f.index, n);
                n += 1;
                if f.last {
                    // Set before the last frame was pushed: never still streaming here.
                    assert_eq!(feed.state(), FeedState::Finished);
                    break;
                }
            }
            None => {
                assert!(start.elapsed().as_secs() < 20, "feed stalled at {n}");
                assert!(feed.queued() < FEED_CAPACITY);
                std::thread::sleep(std::time::Duration::from_micros(50));
            }
        }
    }
    assert!((2381..2390).contains(&n), "{n}");
    assert!(feed.path().is_some_and(|p| p.poses.len() == 120));

    let mut bad = plan(7);
    bad.status = formation_status::NO_PATH;
    let mut lp = feed_loop(cfg, vec![bad]);
    let feed = lp.endpoint::<SetpointFeed>("trajectory").expect("feed");
    assert!(feed.wait_ready(std::time::Duration::from_secs(10)));
    assert_eq!(feed.state(), FeedState::Failed);
    assert!(feed.error().is_some_and(|e| e.contains("status 1")));
}

#[test]
fn a_team_member_moves_its_own_slot_at_the_common_start_time_and_not_before() {
    let cfg = FeedConfig {
        period_s: PERIOD,
        offsets: offsets(),
        limits: limits(),
        request_seq: 7,
        // One robot of a team: its slot's setpoints arrive as slot 0.
        member: Some(2),
    };
    let mut p = plan(7);
    p.start_ns = 300_000_000;
    let mut lp = feed_loop(cfg, vec![p]);
    let frame = lp
        .slot::<Option<SetpointFrame>>("trajectory.frame")
        .expect("slot");
    let due = lp.slot::<bool>("trajectory.due").expect("slot");
    lp.activate().expect("activates");
    let feed = lp.endpoint::<SetpointFeed>("trajectory").expect("feed");
    assert!(feed.wait_ready(std::time::Duration::from_secs(10)));
    for k in 0..60u64 {
        lp.cycle();
        let now = k * 10_000_000;
        let f = *lp.read(frame).expect("frame");
        let d = *lp.read(due).expect("due");
        if now < 300_000_000 {
            assert!(f.is_none() && !d, "moved at {now} ns before the start");
        } else {
            let f = f.unwrap_or_else(|| panic!("no frame at {now} ns"));
            assert_eq!(f.index, (now - 300_000_000) / 10_000_000, "at {now} ns");
            assert!(d);
            if f.index == 0 {
                // Slot 2 of the start pose (0, 0, 0): offset (-1, 1).
                let p = f.setpoints[0].p;
                assert!(
                    (p[0] + 1.0).abs() < 1e-9 && (p[1] - 1.0).abs() < 1e-9,
                    "{p:?}"
                );
            }
        }
        lp.sleep();
        let feed = lp.endpoint::<SetpointFeed>("trajectory").expect("feed");
        // Frames are made ahead of the loop; wait for the next one so the check is on the
        // schedule, not on the thread's speed.
        assert!(feed.wait_ready(std::time::Duration::from_secs(10)));
    }
    let feed = lp.endpoint::<SetpointFeed>("trajectory").expect("feed");
    assert_eq!(feed.motion_start_ns(), Some(300_000_000));
}

/// A loop whose only endpoint is a feed playing `script` (popped from the end).
fn feed_loop(cfg: FeedConfig, mut script: Vec<FormationPlan>) -> ControlLoop<StepClock, AnyTask> {
    let mut b = GraphBuilder::<AnyTask>::new(10_000_000);
    b.add_endpoint(
        "trajectory",
        "graph.devices.trajectory".into(),
        &BTreeMap::new(),
        |p| {
            let plans = move || Ok(Box::new(move || script.pop()) as feed::PlanSource);
            Ok(Box::new(SetpointFeed::bind(cfg, plans, p)?))
        },
    )
    .expect("feed");
    ControlLoop::new(StepClock(0), b.finish().expect("graph"), false).expect("loop")
}

const TEAM: &str = r#"
    [[tasks]]
    name = "setpoints"
    kind = "formation_setpoints"
    budget_us = 0
    inputs = { frame = "trajectory.frame", states = ["robot0.state", "robot1.state"] }

    [[tasks]]
    name = "guard"
    kind = "formation_guard"
    budget_us = 0
    inputs = { due = "trajectory.due", frame = "trajectory.frame", setpoints = "setpoints.held", states = ["robot0.state", "robot1.state"] }
    config = { reading_timeout_s = 0.05 }

    [[tasks]]
    name = "slot_0"
    kind = "slot_tracker"
    budget_us = 0
    inputs = { state = "robot0.state", setpoints = "setpoints.held", guard = "guard.reasons" }
    config = { robot = 0 }

    [[tasks]]
    name = "slot_1"
    kind = "slot_tracker"
    budget_us = 0
    inputs = { state = "robot1.state", setpoints = "setpoints.held", guard = "guard.reasons" }
    config = { robot = 1 }

    [[tasks]]
    name = "goal"
    kind = "formation_goal"
    budget_us = 0
    inputs = { estimates = ["slot_0.estimate", "slot_1.estimate"], setpoints = "setpoints.held", guard = "guard.reasons" }
    config = { goal_speed_mps = 0.05 }
"#;

fn reading(p: [f64; 2], v: [f64; 2], now: u64) -> Reading<PointState> {
    Reading::fresh(PointState { p, v }, now)
}

struct Team {
    b: TaskBench<AnyTask>,
}

impl Team {
    fn new() -> Self {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/missions/formation_carry.toml");
        let (mission, mut robot) = settings::load_mission(&path).expect("mission");
        robot.limits.max_linear_accel_mps2 = 1.0;
        let ctx = runtime::BuildContext {
            robot: &robot,
            mission: Some(&mission),
            goals: &mission.goals,
            period_ns: 10_000_000,
        };
        Self {
            b: TaskBench::new(TEAM, &ctx).expect("builds"),
        }
    }

    /// One cycle with these readings and frame; the accelerations and the guard's reasons.
    fn step(
        &mut self,
        r: [Reading<PointState>; 2],
        frame: Option<SetpointFrame>,
        due: bool,
    ) -> ([[f64; 2]; 2], SafeReasons) {
        self.b.set("robot0.state", r[0]);
        self.b.set("robot1.state", r[1]);
        self.b.set("trajectory.frame", frame);
        self.b.set("trajectory.due", due);
        self.b.step();
        (
            [self.b.get("slot_0.accel"), self.b.get("slot_1.accel")],
            self.b.get("guard.reasons"),
        )
    }
}

#[test]
fn trackers_hold_start_then_follow_and_the_guard_brakes_on_stale_measurements() {
    let mut t = Team::new();
    let (a, r) = t.step(
        [
            reading([1.0, 2.0], [0.0, 0.0], 0),
            reading([3.0, 2.0], [0.0, 0.0], 0),
        ],
        None,
        false,
    );
    assert!(r.is_empty());
    assert_eq!(a[0], [0.0, 0.0], "holds where it stands");
    // A frame 0.1 m ahead of robot 0: it accelerates toward it (kp 16 * 0.1 = 1.6 > 1: clamped).
    let mut f = SetpointFrame::default();
    f.setpoints[0].p = [1.1, 2.0];
    f.setpoints[1].p = [3.0, 2.0];
    let (a, _) = t.step(
        [
            reading([1.0, 2.0], [0.0, 0.0], 10_000_000),
            reading([3.0, 2.0], [0.0, 0.0], 10_000_000),
        ],
        Some(f),
        true,
    );
    assert!((a[0][0] - 1.0).abs() < 1e-12 && a[0][1] == 0.0, "{a:?}");
    // Robot 1's measurement fails for longer than the timeout: everyone brakes.
    for _ in 0..5 {
        t.step(
            [
                reading([1.05, 2.0], [0.4, 0.0], t.b.now()),
                Reading::failed(PointState::default(), hal::ErrorKind::Timeout, 0),
            ],
            Some(f),
            true,
        );
    }
    let mut failed = reading([3.0, 2.0], [0.0, 0.0], 10_000_000);
    failed.status = Status::Failed(hal::ErrorKind::Timeout);
    let (a, r) = t.step(
        [reading([1.05, 2.0], [0.4, 0.0], t.b.now()), failed],
        Some(f),
        true,
    );
    assert_eq!(r, SafeReasons::from(SafeReason::Odometry));
    assert!(a[0][0] < 0.0, "brakes: {a:?}");
    // A due frame that did not come is a starved feed.
    let now = t.b.now();
    let (_, r) = t.step(
        [
            reading([1.1, 2.0], [0.0, 0.0], now),
            reading([3.0, 2.0], [0.0, 0.0], now),
        ],
        None,
        true,
    );
    assert_eq!(r, SafeReasons::from(SafeReason::SetpointFeed));
    // The last frame, everyone at rest on it: complete.
    let mut last = f;
    last.last = true;
    let now = t.b.now();
    let (_, r) = t.step(
        [
            reading([1.1, 2.0], [0.0, 0.0], now),
            reading([3.0, 2.0], [0.0, 0.0], now),
        ],
        Some(last),
        true,
    );
    assert!(r.is_empty());
    assert!(t.b.get::<bool>("goal.complete"));
    // Non-finite setpoints are refused.
    let mut nan = f;
    nan.setpoints[1].v[0] = f64::NAN;
    let now = t.b.now();
    let (a, r) = t.step(
        [
            reading([1.1, 2.0], [0.0, 0.0], now),
            reading([3.0, 2.0], [0.0, 0.0], now),
        ],
        Some(nan),
        true,
    );
    assert_eq!(r, SafeReasons::from(SafeReason::BadSetpoint));
    assert!(a.iter().flatten().all(|x| x.is_finite()));
}

#[test]
fn before_the_motion_each_robot_holds_the_mean_of_its_measurements() {
    let mut t = Team::new();
    // Robot 0 at rest at (1, 2), measured with noise; robot 1 once, then failed readings.
    for (k, x) in [1.02, 0.98, 1.03, 0.97].into_iter().enumerate() {
        let now = k as u64 * 10_000_000;
        let r1 = if k == 0 {
            reading([3.0, 2.0], [0.0, 0.0], now)
        } else {
            Reading::failed(PointState::default(), hal::ErrorKind::Timeout, now)
        };
        t.step([reading([x, 2.0], [0.0, 0.0], now), r1], None, false);
    }
    let held: HeldSetpoints = t.b.get("setpoints.held");
    assert!(
        (held.setpoints[0].p[0] - 1.0).abs() < 1e-12,
        "{:?}",
        held.setpoints[0]
    );
    assert_eq!(held.setpoints[0].p[1], 2.0);
    assert_eq!(
        held.setpoints[1].p,
        [3.0, 2.0],
        "a failed reading does not move the hold"
    );
    // Once the motion has started, the frames rule.
    let mut f = SetpointFrame::default();
    f.setpoints[0].p = [1.5, 2.0];
    f.setpoints[1].p = [3.5, 2.0];
    let now = t.b.now();
    t.step(
        [
            reading([0.0, 0.0], [0.0, 0.0], now),
            reading([0.0, 0.0], [0.0, 0.0], now),
        ],
        Some(f),
        true,
    );
    let held: HeldSetpoints = t.b.get("setpoints.held");
    assert_eq!(held.setpoints[0].p, [1.5, 2.0]);
}

#[test]
fn a_tracker_for_a_slot_the_mission_lacks_is_refused() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../config/missions/formation_carry.toml");
    let (mission, robot) = settings::load_mission(&path).expect("mission");
    let ctx = runtime::BuildContext {
        robot: &robot,
        mission: Some(&mission),
        goals: &mission.goals,
        period_ns: 10_000_000,
    };
    let e = TaskBench::<AnyTask>::new(&TEAM.replace("robot = 1", "robot = 9"), &ctx)
        .err()
        .expect("refused");
    assert_eq!(e.key, "graph.tasks.slot_1.config.robot");
    let no_mission = runtime::BuildContext {
        mission: None,
        ..ctx
    };
    let e = TaskBench::<AnyTask>::new(TEAM, &no_mission)
        .err()
        .expect("refused");
    assert!(e.reason.contains("[formation]"), "{e}");
}
