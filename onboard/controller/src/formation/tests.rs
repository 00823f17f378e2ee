use super::trajectory::{FEED_CAPACITY, Knots, generate, knots, slot};
use super::*;
use crate::runtime::stopwatch::MonotonicStopwatch;
use hal::Reading;
use hal::Status;
use ipc::{FormationPlan, FormationState, formation_status};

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
    };
    // The first plan answers another request and is ignored.
    let mut script = vec![plan(7), plan(3)];
    let mut feed =
        SetpointFeed::spawn(cfg.clone(), move || Ok(move || script.pop())).expect("feed thread");
    assert!(feed.wait_ready(std::time::Duration::from_secs(10)));
    let mut n = 0u64;
    let start = std::time::Instant::now();
    loop {
        match feed.pop() {
            Some(f) => {
                assert_eq!(f.index, n);
                n += 1;
                if f.last {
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
    assert_eq!(feed.state(), FeedState::Finished);
    assert!(feed.path().is_some_and(|p| p.poses.len() == 120));

    let mut bad = plan(7);
    bad.status = formation_status::NO_PATH;
    let mut once = Some(bad);
    let feed = SetpointFeed::spawn(cfg, move || Ok(move || once.take())).expect("feed thread");
    assert!(feed.wait_ready(std::time::Duration::from_secs(10)));
    assert_eq!(feed.state(), FeedState::Failed);
    assert!(feed.error().is_some_and(|e| e.contains("status 1")));
}

fn task_config(m: usize) -> FormationTaskConfig {
    FormationTaskConfig {
        period_ns: 10_000_000,
        robots: m,
        kp: 16.0,
        kd: 8.0,
        max_accel_mps2: 1.0,
        reading_timeout_ns: 50_000_000,
        goal_tolerance_m: 0.05,
        goal_speed_mps: 0.05,
        budgets_ns: [0; crate::runtime::stats::MAX_TASKS],
    }
}

fn reading(p: [f64; 2], v: [f64; 2], now: u64) -> Reading<PointState> {
    Reading::fresh(PointState { p, v }, now)
}

#[test]
fn trackers_hold_start_then_follow_and_safety_brakes_on_stale_measurements() {
    let mut t = FormationTasks::new(&task_config(2));
    let (mut out, mut ev, mut stats) = (
        FormationOutputs::default(),
        crate::events::EventBuffer::default(),
        crate::runtime::LoopStats::default(),
    );
    let mut input = FormationInputs::default();
    input.readings[0] = reading([1.0, 2.0], [0.0, 0.0], 0);
    input.readings[1] = reading([3.0, 2.0], [0.0, 0.0], 0);
    t.process(&input, &mut out, &mut ev, &mut stats, &MonotonicStopwatch);
    assert_eq!(out.safe_state, 0);
    assert_eq!(out.accel[0], [0.0, 0.0], "holds where it stands");
    // A frame 0.1 m ahead of robot 0: it accelerates toward it (kp 16 * 0.1 = 1.6 > 1: clamped).
    let mut f = SetpointFrame::default();
    f.setpoints[0].p = [1.1, 2.0];
    f.setpoints[1].p = [3.0, 2.0];
    input.now_ns = 10_000_000;
    input.frame = Some(f);
    input.frame_due = true;
    t.process(&input, &mut out, &mut ev, &mut stats, &MonotonicStopwatch);
    assert!((out.accel[0][0] - 1.0).abs() < 1e-12 && out.accel[0][1] == 0.0);
    // Robot 1's measurement fails for longer than the timeout: everyone brakes.
    input.readings[0] = reading([1.05, 2.0], [0.4, 0.0], 60_000_000);
    input.readings[1].status = Status::Failed(hal::ErrorKind::Timeout);
    input.now_ns = 60_000_000;
    input.frame = Some(f);
    t.process(&input, &mut out, &mut ev, &mut stats, &MonotonicStopwatch);
    assert_eq!(out.safe_state, tasks::formation_safe::MEASUREMENT);
    assert!(out.accel[0][0] < 0.0, "brakes: {:?}", out.accel[0]);
    // A due frame that did not come is a starved feed.
    input.readings[1] = reading([3.0, 2.0], [0.0, 0.0], 70_000_000);
    input.readings[0] = reading([1.1, 2.0], [0.0, 0.0], 70_000_000);
    input.now_ns = 70_000_000;
    input.frame = None;
    t.process(&input, &mut out, &mut ev, &mut stats, &MonotonicStopwatch);
    assert_eq!(out.safe_state, tasks::formation_safe::FEED);
    // The last frame, everyone at rest on it: complete.
    let mut last = f;
    last.last = true;
    input.frame = Some(last);
    input.now_ns = 80_000_000;
    input.readings[0].stamp_ns = 80_000_000;
    input.readings[1].stamp_ns = 80_000_000;
    t.process(&input, &mut out, &mut ev, &mut stats, &MonotonicStopwatch);
    assert_eq!(out.safe_state, 0);
    assert!(out.mission_complete && t.mission_complete());
    // Non-finite setpoints are refused.
    let mut nan = f;
    nan.setpoints[1].v[0] = f64::NAN;
    input.frame = Some(nan);
    t.process(&input, &mut out, &mut ev, &mut stats, &MonotonicStopwatch);
    assert_eq!(out.safe_state, tasks::formation_safe::BAD_SETPOINT);
    assert!(out.accel.iter().flatten().all(|a| a.is_finite()));
}

#[test]
fn task_names_follow_the_robot_count() {
    assert_eq!(
        task_names(2),
        vec!["setpoints", "slot_0", "slot_1", "safety"]
    );
    assert_eq!(task_names(99).len(), MAX_ROBOTS + 2);
}
