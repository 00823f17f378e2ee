//! Proves the formation loop allocates nothing after start-up while the trajectory thread runs
//! Ruckig beside it (normal tracking, failed and NaN measurements, refused commands), and
//! measures why Ruckig itself must stay out of the cycle.

use std::time::Duration;

use controller::alloc_count::{CountingAllocator, thread_allocations};
use controller::formation::{
    FeedConfig, FeedState, FormationLoop, FormationTaskConfig, PointFleet, PointState,
    SetpointFeed, SetpointLimits,
};
use hal::{ErrorKind, Nanos, Reading};
use ipc::{FormationPlan, FormationState, formation_status};

#[global_allocator]
static ALLOCATOR: CountingAllocator<std::alloc::System> = CountingAllocator(std::alloc::System);

struct StepClock(Nanos);

impl hal::Clock for StepClock {
    fn now(&self) -> Nanos {
        self.0
    }
    fn sleep_until(&mut self, deadline: Nanos) {
        self.0 = self.0.max(deadline);
    }
}

/// Point robots integrated once per cycle, with scripted faults.
struct ScriptedFleet {
    p: [[f64; 2]; 5],
    v: [[f64; 2]; 5],
    reads: u64,
}

impl PointFleet for ScriptedFleet {
    fn read(&mut self, i: usize, now: Nanos) -> Reading<PointState> {
        self.reads += 1;
        let s = PointState {
            p: self.p[i],
            v: self.v[i],
        };
        match self.reads % 2000 {
            100..=400 => Reading::failed(s, ErrorKind::Timeout, now),
            700 => Reading::fresh(
                PointState {
                    p: [f64::NAN, 0.0],
                    ..s
                },
                now,
            ),
            _ => Reading::fresh(s, now),
        }
    }
    fn command(&mut self, i: usize, a: [f64; 2], _now: Nanos) -> Result<(), ErrorKind> {
        assert!(a[0].is_finite() && a[1].is_finite());
        for ((v, p), a) in self.v[i].iter_mut().zip(&mut self.p[i]).zip(a) {
            *v += a * 0.01;
            *p += *v * 0.01;
        }
        if self.reads.is_multiple_of(97) {
            Err(ErrorKind::Disconnected)
        } else {
            Ok(())
        }
    }
}

const OFFSETS: [[f64; 2]; 5] = [
    [0.0, 0.0],
    [1.0, 1.0],
    [-1.0, 1.0],
    [-1.0, -1.0],
    [1.0, -1.0],
];

fn plan() -> FormationPlan {
    let mut p = FormationPlan {
        request_seq: 1,
        plan_seq: 1,
        dt_s: 0.2,
        status: formation_status::OK,
        ..FormationPlan::default()
    };
    let n = 100;
    let mut x = 0.0;
    for k in 0..n {
        let t = 0.2 * k as f64;
        let v = (0.1 * t)
            .min(0.3)
            .min(0.1 * (0.2 * (n - 1) as f64 - t))
            .max(0.0);
        if k > 0 {
            x += v * 0.2;
        }
        p.states[k] = FormationState {
            t_s: t,
            x,
            y: 0.1 * x,
            theta: 0.05 * x,
        };
    }
    p.len = n as u32;
    p
}

#[test]
fn formation_cycles_never_allocate_while_ruckig_runs_beside_them() {
    let limits = SetpointLimits {
        max_velocity_mps: 0.9,
        max_acceleration_mps2: 0.8,
        max_jerk_mps3: 2.0,
    };
    let mut once = Some(plan());
    let feed = SetpointFeed::spawn(
        FeedConfig {
            period_s: 0.01,
            offsets: OFFSETS.to_vec(),
            limits,
            request_seq: 1,
        },
        move || Ok(move || once.take()),
    )
    .expect("feed");
    let config = FormationTaskConfig {
        period_ns: 10_000_000,
        robots: 5,
        kp: 16.0,
        kd: 8.0,
        max_accel_mps2: 1.0,
        reading_timeout_ns: 100_000_000,
        goal_tolerance_m: 0.05,
        goal_speed_mps: 0.05,
        budgets_ns: [0; 8],
    };
    let fleet = ScriptedFleet {
        p: OFFSETS,
        v: [[0.0; 2]; 5],
        reads: 0,
    };
    let mut lp = FormationLoop::new(StepClock(0), fleet, feed, &config);
    for _ in 0..5 {
        lp.cycle();
        lp.clear_events();
        lp.sleep();
    }
    let before = thread_allocations();
    let mut safe_seen = 0;
    let mut frames_seen = 0;
    for _ in 0..3_000 {
        // Lock-step: between cycles the runner waits until this period's frame is there.
        assert!(lp.source().wait_ready(Duration::from_secs(10)));
        lp.cycle();
        if lp.outputs().safe_state != 0 {
            safe_seen += 1;
        }
        if lp.inputs().frame.is_some() {
            frames_seen += 1;
        }
        lp.clear_events();
        lp.sleep();
    }
    assert_eq!(thread_allocations() - before, 0, "the loop allocated");
    assert_eq!(lp.stats().alloc_per_cycle_max, 0);
    assert_eq!(lp.source().state(), FeedState::Finished);
    assert!(lp.outputs().motion_done);
    assert!(frames_seen > 1_900, "frames tracked: {frames_seen}");
    assert!(
        safe_seen > 100,
        "the scripted faults drove the safe state: {safe_seen}"
    );
}

/// The measurement behind the design (see `controller::formation::trajectory`): the crates.io
/// bindings allocate in every call the loop would need.
#[test]
fn ruckig_calls_allocate_so_they_stay_out_of_the_cycle() {
    use ruckig::{InputParameter, OutputParameter, Ruckig, Trajectory};
    let mut otg = Ruckig::new_direct(2, 0.01);
    let mut input = InputParameter::new(2);
    let mut output = OutputParameter::new_direct(2);
    input.target_position = vec![1.0, 0.5];
    input.max_velocity = vec![1.0; 2];
    input.max_acceleration = vec![1.0; 2];
    input.max_jerk = vec![2.0; 2];
    let _ = otg.update(&mut input, &mut output);
    output.pass_to_input(&mut input);

    let a0 = thread_allocations();
    let _ = otg.update(&mut input, &mut output);
    let update = thread_allocations() - a0;
    let a0 = thread_allocations();
    output.pass_to_input(&mut input);
    let pass = thread_allocations() - a0;

    let mut traj = Trajectory::new_direct(2);
    let _ = otg.calculate(&mut input, &mut traj);
    let a0 = thread_allocations();
    let (p, _, _) = traj.at_time(0.1);
    let at_time = thread_allocations() - a0;
    drop(p);
    eprintln!(
        "ruckig 0.19 allocations per call (Rust side only): update {update}, \
         pass_to_input {pass}, at_time {at_time}"
    );
    assert!(update > 0 && pass > 0 && at_time > 0);
}
