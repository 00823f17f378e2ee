//! The UGV task set: state estimation, plan client, path following, safety, radio — in that order.
//!
//! Tasks are pure steps over typed inputs and outputs with the clock passed in (after Copper):
//! [`UgvInputs`] holds everything a cycle takes in, [`UgvOutputs`] everything it gives out, so
//! that a record of the inputs replays to bit-identical outputs.

pub mod estimator;
pub mod follower;
pub mod plan_client;
pub mod radio;
pub mod safety;

use hal::base::{Odometry, VelocityCommand};
use hal::wifi::WifiReadings;
use hal::{Nanos, Reading};
use ipc::{DoaReport, Ping, Plan, PlanRequest, Pong, RadioSample, RobotState};
use serde::{Deserialize, Serialize};

use crate::events::{EventBuffer, LoopEvent};
use crate::runtime::{LoopStats, Stopwatch, TaskSlot};

pub use estimator::{EstimatedState, StateEstimator};
pub use follower::PathFollower;
pub use plan_client::PlanClient;
pub use radio::{RadioTask, RadioTaskConfig};
pub use safety::Safety;

/// The most goals a mission gives the controller.
pub const MAX_GOALS: usize = 16;

/// A goal for the task set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GoalSpec {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Reached within, m.
    pub tolerance_m: f64,
}

/// Everything the UGV tasks are configured with (recorded in every record's header, so that a
/// replay builds the same tasks).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UgvTaskConfig {
    /// Control period, ns.
    pub period_ns: Nanos,
    /// Forward speed limit, m/s.
    pub max_linear_mps: f64,
    /// Yaw-rate limit, rad/s.
    pub max_angular_radps: f64,
    /// Forward acceleration limit, m/s².
    pub max_linear_accel_mps2: f64,
    /// Yaw acceleration limit, rad/s².
    pub max_angular_accel_radps2: f64,
    /// Pure-pursuit look-ahead, m.
    pub lookahead_m: f64,
    /// Odometry older than this: safe state, ns.
    pub odometry_timeout_ns: Nanos,
    /// Planner silent for this long: safe state, ns.
    pub planner_timeout_ns: Nanos,
    /// Ping period, ns.
    pub ping_period_ns: Nanos,
    /// Consecutive deadline misses before the safe state.
    pub overrun_limit: u32,
    /// Budgets of the five tasks, ns.
    pub budgets_ns: [Nanos; 5],
    /// Goals in order.
    pub goals: Vec<GoalSpec>,
    /// The radio task (WiFi samples and DoA): the robot file's `[radio]` section, or its defaults
    /// (annex C's five adapters, the world-fit DoA). `None` only in hand-built configurations:
    /// samples are then forwarded with adapter 0 as the link adapter, and no DoA runs.
    #[serde(default)]
    pub radio: Option<RadioTaskConfig>,
}

impl UgvTaskConfig {
    /// The task configuration of `robot` on a mission with `goals`.
    pub fn new(robot: &settings::RobotConfig, goals: &[settings::mission::Goal]) -> Self {
        let c = &robot.control;
        let ns = hal::clock::secs_to_nanos;
        let b = &c.budgets_us;
        Self {
            period_ns: robot.period_ns(),
            max_linear_mps: robot.limits.max_linear_mps,
            max_angular_radps: robot.limits.max_angular_radps,
            max_linear_accel_mps2: robot.limits.max_linear_accel_mps2,
            max_angular_accel_radps2: robot.limits.max_angular_accel_radps2,
            lookahead_m: c.lookahead_m,
            odometry_timeout_ns: ns(c.odometry_timeout_s),
            planner_timeout_ns: ns(c.planner_timeout_s),
            ping_period_ns: ns(c.planner_ping_period_s),
            overrun_limit: c.overrun_limit,
            budgets_ns: [
                b.state_estimator,
                b.plan_client,
                b.path_follower,
                b.safety,
                b.radio,
            ]
            .map(|us| (us * 1e3).round() as Nanos),
            goals: goals
                .iter()
                .take(MAX_GOALS)
                .map(|g| GoalSpec {
                    x: g.x,
                    y: g.y,
                    tolerance_m: g.tolerance_m,
                })
                .collect(),
            radio: Some(RadioTaskConfig::new(&robot.radio_or_default())),
        }
    }
}

/// What one cycle takes in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UgvInputs {
    /// Controller time at the start of the cycle, ns.
    pub now_ns: Nanos,
    /// Odometry.
    pub odometry: Reading<Odometry>,
    /// A plan received this cycle.
    pub plan: Option<Plan>,
    /// A planner answer received this cycle.
    pub pong: Option<Pong>,
    /// Consecutive deadline misses before this cycle.
    pub overrun_streak: u32,
    /// The base rejected the previous cycle's command.
    pub base_fault: Option<hal::ErrorKind>,
    /// Every WiFi adapter's reading (none on a robot without WiFi).
    pub wifi: WifiReadings,
}

impl Default for UgvInputs {
    fn default() -> Self {
        Self {
            now_ns: 0,
            odometry: Reading::failed(Odometry::default(), hal::ErrorKind::Disconnected, 0),
            plan: None,
            pong: None,
            overrun_streak: 0,
            base_fault: None,
            wifi: WifiReadings::default(),
        }
    }
}

/// What one cycle gives out.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UgvOutputs {
    /// The base command.
    pub command: VelocityCommand,
    /// The robot state to publish.
    pub state: RobotState,
    /// A plan request to send.
    pub plan_request: Option<PlanRequest>,
    /// A ping to send.
    pub ping: Option<Ping>,
    /// A new WiFi sample with the pose it was taken at (radio planner, operator station).
    pub radio_sample: Option<RadioSample>,
    /// A new direction-of-arrival report (operator station).
    pub doa: Option<DoaReport>,
}

/// Names of the tasks, in run order.
pub const TASK_NAMES: [&str; 5] = [
    "state_estimator",
    "plan_client",
    "path_follower",
    "safety",
    "radio",
];

/// The UGV task list.
pub struct UgvTasks {
    slots: [TaskSlot; 5],
    estimator: StateEstimator,
    plan_client: PlanClient,
    follower: PathFollower,
    safety: Safety,
    radio: RadioTask,
    cycle: u64,
}

impl UgvTasks {
    /// Builds the tasks (start-up: may allocate).
    pub fn new(config: &UgvTaskConfig) -> Self {
        let slot = |i: usize| TaskSlot {
            name: TASK_NAMES[i],
            divisor: 1,
            budget_ns: config.budgets_ns[i],
        };
        Self {
            slots: [slot(0), slot(1), slot(2), slot(3), slot(4)],
            estimator: StateEstimator::new(config),
            plan_client: PlanClient::new(config),
            follower: PathFollower::new(config),
            safety: Safety::new(config),
            radio: RadioTask::new(config.radio.as_ref()),
            cycle: 0,
        }
    }

    /// The task slots (names, divisors, budgets).
    pub fn slots(&self) -> &[TaskSlot] {
        &self.slots
    }

    /// True once every goal is reached.
    pub fn mission_complete(&self) -> bool {
        self.plan_client.complete()
    }

    /// Runs every due task in order; per-task compute time goes into `stats`.
    pub fn process(
        &mut self,
        input: &UgvInputs,
        out: &mut UgvOutputs,
        events: &mut EventBuffer,
        stats: &mut LoopStats,
        watch: &impl Stopwatch,
    ) {
        let now = input.now_ns;
        let cycle = self.cycle;
        self.cycle += 1;
        *out = UgvOutputs::default();
        let mut est = self.estimator.last();
        for i in 0..self.slots.len() {
            let slot = self.slots[i];
            if !slot.due(cycle) {
                continue;
            }
            let t0 = watch.now_ns();
            match i {
                0 => est = self.estimator.process(input),
                1 => self.plan_client.process(input, &est, out, events),
                2 => out.command = self.follower.process(now, &est, &self.plan_client),
                3 => self
                    .safety
                    .process(input, &est, &self.plan_client, out, events),
                _ => self.radio.process(input, &est, out),
            }
            let dt = watch.now_ns().saturating_sub(t0);
            let ts = &mut stats.tasks[i];
            ts.compute.record(dt);
            if slot.budget_ns > 0 && dt > slot.budget_ns {
                ts.budget_overruns += 1;
                events.push(LoopEvent::BudgetOverrun {
                    at_ns: now,
                    task: i as u8,
                    compute_ns: dt,
                });
            }
        }
        let goal = self.plan_client.current_goal();
        out.state = RobotState {
            stamp_ns: now,
            cycle,
            pose: ipc::Pose2 {
                x: est.x_m,
                y: est.y_m,
                yaw: est.yaw_rad,
            },
            linear_mps: est.linear_mps,
            angular_radps: est.angular_radps,
            goal: ipc::Point2 {
                x: goal.x,
                y: goal.y,
            },
            goal_index: self.plan_client.goal_index() as u32,
            safe_state: self.safety.reasons(),
            mission_complete: self.plan_client.complete() as u32,
            reserved: 0,
        };
    }
}

/// The smallest signed difference a - b of two angles, in (-pi, pi].
pub(crate) fn angle_diff(a: f64, b: f64) -> f64 {
    let mut d = (a - b) % core::f64::consts::TAU;
    if d > core::f64::consts::PI {
        d -= core::f64::consts::TAU;
    } else if d <= -core::f64::consts::PI {
        d += core::f64::consts::TAU;
    }
    d
}

#[cfg(test)]
mod tests;
