//! The formation tasks: `setpoints`, one `slot_i` tracker per robot, `safety` — in that order.
//!
//! Pure steps over [`FormationInputs`] and [`FormationOutputs`]; nothing here allocates, blocks or
//! panics (fixed arrays, every index bounded by [`MAX_ROBOTS`]).

use hal::{Nanos, Reading, Status};

use crate::events::{EventBuffer, LoopEvent};
use crate::runtime::stats::MAX_TASKS;
use crate::runtime::{LoopStats, Stopwatch};

use super::{MAX_ROBOTS, PointState, Setpoint, SetpointFrame};

/// Bits of [`FormationOutputs::safe_state`]: why every robot brakes.
pub mod formation_safe {
    /// A robot's measurement is stale or failed (the same bit as `ipc::safe_reason::ODOMETRY`).
    pub const MEASUREMENT: u32 = ipc::safe_reason::ODOMETRY;
    /// The trajectory thread did not deliver this period's setpoints.
    pub const FEED: u32 = 1 << 5;
    /// A setpoint frame held non-finite numbers.
    pub const BAD_SETPOINT: u32 = 1 << 6;
}

/// Everything the formation tasks are configured with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FormationTaskConfig {
    /// Control period, ns.
    pub period_ns: Nanos,
    /// Robots in the formation (at most [`MAX_ROBOTS`]).
    pub robots: usize,
    /// Position gain, 1/s².
    pub kp: f64,
    /// Velocity gain, 1/s.
    pub kd: f64,
    /// Largest commanded acceleration, m/s².
    pub max_accel_mps2: f64,
    /// A robot measurement older than this puts every robot in the safe state, ns.
    pub reading_timeout_ns: Nanos,
    /// At the end, every robot within this distance of its final setpoint is the goal, m.
    pub goal_tolerance_m: f64,
    /// ... and slower than this, m/s.
    pub goal_speed_mps: f64,
    /// Budgets per task (task-list order), ns; 0: none.
    pub budgets_ns: [Nanos; MAX_TASKS],
}

/// A cycle's inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FormationInputs {
    /// Controller time, ns.
    pub now_ns: Nanos,
    /// Every robot's measurement.
    pub readings: [Reading<PointState>; MAX_ROBOTS],
    /// This period's setpoint frame, when the feed delivered one.
    pub frame: Option<SetpointFrame>,
    /// Whether a frame was due this period (the motion has started and has not ended).
    pub frame_due: bool,
}

impl Default for FormationInputs {
    fn default() -> Self {
        Self {
            now_ns: 0,
            readings: [Reading::failed(PointState::default(), hal::ErrorKind::Other, 0);
                MAX_ROBOTS],
            frame: None,
            frame_due: false,
        }
    }
}

/// A cycle's outputs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FormationOutputs {
    /// Commanded accelerations, m/s².
    pub accel: [[f64; 2]; MAX_ROBOTS],
    /// The setpoints tracked this cycle.
    pub setpoints: [Setpoint; MAX_ROBOTS],
    /// [`formation_safe`] bits; 0 when tracking normally.
    pub safe_state: u32,
    /// Index of the frame tracked (0 before the motion).
    pub frame_index: u64,
    /// Plan time of the setpoints, s.
    pub path_time_s: f64,
    /// Lag of the setpoints behind the plan's schedule, s.
    pub schedule_lag_s: f64,
    /// The last frame has been reached.
    pub motion_done: bool,
    /// Every robot has come to rest at its final slot.
    pub mission_complete: bool,
}

/// The task set's state between cycles.
#[derive(Debug, Clone)]
pub struct FormationTasks {
    config: FormationTaskConfig,
    held: [Setpoint; MAX_ROBOTS],
    estimate: [PointState; MAX_ROBOTS],
    last_fresh_ns: [Option<Nanos>; MAX_ROBOTS],
    holding_start: bool,
    frame: SetpointFrame,
    motion_done: bool,
    complete: bool,
    last_safe: u32,
    cycle: u64,
}

impl FormationTasks {
    /// The task set (start-up).
    pub fn new(config: &FormationTaskConfig) -> Self {
        let mut config = *config;
        config.robots = config.robots.min(MAX_ROBOTS);
        Self {
            config,
            held: [Setpoint::default(); MAX_ROBOTS],
            estimate: [PointState::default(); MAX_ROBOTS],
            last_fresh_ns: [None; MAX_ROBOTS],
            holding_start: true,
            frame: SetpointFrame::default(),
            motion_done: false,
            complete: false,
            last_safe: 0,
            cycle: 0,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &FormationTaskConfig {
        &self.config
    }

    /// Every robot at rest at its final slot.
    pub fn mission_complete(&self) -> bool {
        self.complete
    }

    /// Runs the tasks in order; each is timed into `stats`.
    pub fn process(
        &mut self,
        input: &FormationInputs,
        out: &mut FormationOutputs,
        events: &mut EventBuffer,
        stats: &mut LoopStats,
        watch: &impl Stopwatch,
    ) {
        let m = self.config.robots;
        let now = input.now_ns;
        *out = FormationOutputs::default();
        let mut bad_setpoint = false;
        // Task list: 0 = setpoints, 1..=m = slot trackers, m + 1 = safety.
        for task in 0..m + 2 {
            let t0 = watch.now_ns();
            if task == 0 {
                bad_setpoint = self.take_setpoints(input);
            } else if task <= m {
                out.accel[task - 1] = self.track(task - 1, input);
            } else {
                self.safety(input, bad_setpoint, out, events);
            }
            let dt = watch.now_ns().saturating_sub(t0);
            if let Some(ts) = stats.tasks.get_mut(task) {
                ts.compute.record(dt);
                let budget = self.config.budgets_ns.get(task).copied().unwrap_or(0);
                if budget > 0 && dt > budget {
                    ts.budget_overruns += 1;
                    events.push(LoopEvent::BudgetOverrun {
                        at_ns: now,
                        task: task as u8,
                        compute_ns: dt,
                    });
                }
            }
        }
        out.setpoints = self.held;
        out.frame_index = self.frame.index;
        out.path_time_s = self.frame.path_time_s;
        out.schedule_lag_s = self.frame.schedule_lag_s;
        out.motion_done = self.motion_done;
        out.mission_complete = self.complete;
        self.cycle += 1;
    }

    /// `setpoints`: takes this period's frame; before the motion each robot holds where it was
    /// first measured. True when the frame was unusable (it is then ignored).
    fn take_setpoints(&mut self, input: &FormationInputs) -> bool {
        let m = self.config.robots;
        if self.holding_start {
            for i in 0..m {
                if self.last_fresh_ns[i].is_none() && input.readings[i].is_fresh() {
                    self.held[i] = Setpoint {
                        p: input.readings[i].value.p,
                        ..Setpoint::default()
                    };
                }
            }
        }
        let Some(f) = input.frame else { return false };
        let finite = f.setpoints[..m]
            .iter()
            .all(|s| s.p.iter().chain(&s.v).chain(&s.a).all(|x| x.is_finite()));
        if !finite {
            return true;
        }
        self.holding_start = false;
        self.frame = f;
        self.held = f.setpoints;
        if f.last {
            self.motion_done = true;
        }
        false
    }

    /// `slot_i`: feed-forward acceleration plus PD on robot `i`'s position and velocity errors.
    fn track(&mut self, i: usize, input: &FormationInputs) -> [f64; 2] {
        let r = &input.readings[i];
        if r.status == Status::Fresh && r.value.p.iter().chain(&r.value.v).all(|x| x.is_finite()) {
            self.estimate[i] = r.value;
            self.last_fresh_ns[i] = Some(r.stamp_ns);
        }
        let (sp, est, c) = (&self.held[i], &self.estimate[i], &self.config);
        let a = [
            sp.a[0] + c.kp * (sp.p[0] - est.p[0]) + c.kd * (sp.v[0] - est.v[0]),
            sp.a[1] + c.kp * (sp.p[1] - est.p[1]) + c.kd * (sp.v[1] - est.v[1]),
        ];
        clamp_norm(a, c.max_accel_mps2)
    }

    /// `safety`: stale measurements, a starved feed or a bad frame brake every robot; detects
    /// the end of the mission.
    fn safety(
        &mut self,
        input: &FormationInputs,
        bad_setpoint: bool,
        out: &mut FormationOutputs,
        events: &mut EventBuffer,
    ) {
        let m = self.config.robots;
        let now = input.now_ns;
        let mut reasons = 0;
        let stale = self.last_fresh_ns[..m]
            .iter()
            .any(|t| t.is_none_or(|t| now.saturating_sub(t) > self.config.reading_timeout_ns));
        if stale {
            reasons |= formation_safe::MEASUREMENT;
        }
        if input.frame_due && input.frame.is_none() && !self.motion_done {
            reasons |= formation_safe::FEED;
        }
        if bad_setpoint {
            reasons |= formation_safe::BAD_SETPOINT;
        }
        if reasons != 0 {
            // Brake: cancel the estimated velocity within one second, saturated.
            for i in 0..m {
                let v = self.estimate[i].v;
                out.accel[i] = clamp_norm(
                    [-self.config.kd * v[0], -self.config.kd * v[1]],
                    self.config.max_accel_mps2,
                );
            }
        }
        if reasons != self.last_safe {
            if reasons != 0 {
                events.push(LoopEvent::SafeStateEntered {
                    at_ns: now,
                    reasons,
                });
            } else {
                events.push(LoopEvent::SafeStateLeft { at_ns: now });
            }
            self.last_safe = reasons;
        }
        out.safe_state = reasons;
        if self.motion_done && !self.complete && reasons == 0 {
            let at_rest = (0..m).all(|i| {
                let (e, s) = (&self.estimate[i], &self.held[i]);
                (e.p[0] - s.p[0]).hypot(e.p[1] - s.p[1]) <= self.config.goal_tolerance_m
                    && e.v[0].hypot(e.v[1]) <= self.config.goal_speed_mps
            });
            if at_rest {
                self.complete = true;
                events.push(LoopEvent::GoalReached {
                    at_ns: now,
                    index: 0,
                });
            }
        }
    }
}

/// `v` scaled down to norm `max` when longer; non-finite gives zero.
fn clamp_norm(v: [f64; 2], max: f64) -> [f64; 2] {
    let n = v[0].hypot(v[1]);
    if !n.is_finite() {
        [0.0, 0.0]
    } else if n > max && n > 0.0 {
        [v[0] * max / n, v[1] * max / n]
    } else {
        v
    }
}
