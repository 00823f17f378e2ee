//! The plan client: goals in order, plan requests, plan acceptance, and planner liveness.
//!
//! The planner is another process: it can be slow, die, or come back without memory of us. The
//! client pings it every `ping_period`; no answer within `planner_timeout` means it is lost
//! (the safety task stops the base); when it answers again the client asks anew.

use hal::Nanos;
use ipc::{Ping, Plan, PlanRequest, Pose2, plan_status};

use super::{EstimatedState, GoalSpec, MAX_GOALS, UgvInputs, UgvOutputs, UgvTaskConfig};
use crate::events::{EventBuffer, LoopEvent};

/// An unanswered request is sent again after this long (ours: twice a generous A* time on a
/// 100 m yard, and short enough that a lost message costs the robot little).
const REQUEST_RETRY_NS: Nanos = 1_000_000_000;

/// After "no path" the client asks again this often, in case the map changed.
const NO_PATH_RETRY_NS: Nanos = 2_000_000_000;

/// Goals, plans and planner liveness.
pub struct PlanClient {
    goals: heapless::Vec<GoalSpec, MAX_GOALS>,
    goal_index: usize,
    complete: bool,
    request_seq: u64,
    last_request_ns: Option<Nanos>,
    plan: Plan,
    plan_valid: bool,
    no_path: bool,
    answered_seq: u64,
    ping_seq: u64,
    last_ping_ns: Option<Nanos>,
    last_pong_ns: Option<Nanos>,
    alive: bool,
    timeout_ns: Nanos,
    ping_period_ns: Nanos,
}

impl PlanClient {
    /// A client for `config`'s goals (start-up).
    pub fn new(config: &UgvTaskConfig) -> Self {
        let mut goals = heapless::Vec::new();
        for g in config.goals.iter().take(MAX_GOALS) {
            let _ = goals.push(*g);
        }
        Self {
            complete: goals.is_empty(),
            goals,
            goal_index: 0,
            request_seq: 0,
            last_request_ns: None,
            plan: Plan::default(),
            plan_valid: false,
            no_path: false,
            answered_seq: 0,
            ping_seq: 0,
            last_ping_ns: None,
            last_pong_ns: None,
            alive: true,
            timeout_ns: config.planner_timeout_ns,
            ping_period_ns: config.ping_period_ns,
        }
    }

    /// The goal being driven to (the last one once complete).
    pub fn current_goal(&self) -> GoalSpec {
        let i = self.goal_index.min(self.goals.len().saturating_sub(1));
        self.goals.get(i).copied().unwrap_or(GoalSpec {
            x: 0.0,
            y: 0.0,
            tolerance_m: 0.0,
        })
    }

    /// Index of the current goal.
    pub fn goal_index(&self) -> usize {
        self.goal_index
    }

    /// Every goal reached.
    pub fn complete(&self) -> bool {
        self.complete
    }

    /// The planner answered within its timeout.
    pub fn planner_alive(&self) -> bool {
        self.alive
    }

    /// The planner said there is no path to the current goal.
    pub fn no_path(&self) -> bool {
        self.no_path
    }

    /// The plan to follow, when there is a valid one for the current goal.
    pub fn plan(&self) -> Option<&Plan> {
        (self.plan_valid && !self.complete).then_some(&self.plan)
    }

    /// One cycle.
    pub fn process(
        &mut self,
        input: &UgvInputs,
        est: &EstimatedState,
        out: &mut UgvOutputs,
        events: &mut EventBuffer,
    ) {
        let now = input.now_ns;
        self.update_liveness(input, now);
        if let Some(plan) = &input.plan {
            self.accept(plan, now, events);
        }
        self.check_goal(est, now, events);
        if self.complete {
            return;
        }
        if self
            .last_ping_ns
            .is_none_or(|t| now.saturating_sub(t) >= self.ping_period_ns)
        {
            self.ping_seq += 1;
            self.last_ping_ns = Some(now);
            out.ping = Some(Ping {
                seq: self.ping_seq,
                stamp_ns: now,
            });
        }
        if self.alive && est.valid && self.needs_request(now) {
            self.request_seq += 1;
            self.last_request_ns = Some(now);
            let g = self.current_goal();
            out.plan_request = Some(PlanRequest {
                seq: self.request_seq,
                stamp_ns: now,
                start: Pose2 {
                    x: est.x_m,
                    y: est.y_m,
                    yaw: est.yaw_rad,
                },
                goal: ipc::Point2 { x: g.x, y: g.y },
                goal_tolerance_m: g.tolerance_m,
            });
        }
    }

    fn update_liveness(&mut self, input: &UgvInputs, now: Nanos) {
        // The planner gets one timeout of grace from the first cycle.
        let last = *self.last_pong_ns.get_or_insert(now);
        let mut last = last;
        if let Some(p) = input.pong
            && p.seq <= self.ping_seq
            && p.seq > 0
        {
            last = now;
            self.last_pong_ns = Some(now);
        }
        let alive = now.saturating_sub(last) <= self.timeout_ns;
        if alive && !self.alive {
            // It may have restarted without our request: ask again at once.
            self.last_request_ns = None;
            self.answered_seq = 0;
        }
        self.alive = alive;
    }

    fn accept(&mut self, plan: &Plan, now: Nanos, events: &mut EventBuffer) {
        if plan.request_seq != self.request_seq || plan.request_seq == 0 {
            return; // an answer to an older goal or start
        }
        if self.answered_seq == plan.request_seq
            && self.plan_valid
            && plan.plan_seq <= self.plan.plan_seq
        {
            return; // a duplicate
        }
        self.answered_seq = plan.request_seq;
        match plan.status {
            plan_status::OK | plan_status::START_BLOCKED if plan.len > 0 => {
                self.plan = *plan;
                self.plan_valid = true;
                self.no_path = false;
                events.push(LoopEvent::PlanAccepted {
                    at_ns: now,
                    plan_seq: plan.plan_seq,
                    len: plan.len,
                });
            }
            plan_status::MAP_CHANGED => {
                // The map changed under the path: stop following it and ask again now.
                self.plan_valid = false;
                self.no_path = false;
                self.last_request_ns = None;
            }
            _ => {
                self.plan_valid = false;
                self.no_path = true;
            }
        }
    }

    fn check_goal(&mut self, est: &EstimatedState, now: Nanos, events: &mut EventBuffer) {
        if self.complete || !est.valid {
            return;
        }
        let g = self.current_goal();
        if (est.x_m - g.x).hypot(est.y_m - g.y) <= g.tolerance_m {
            events.push(LoopEvent::GoalReached {
                at_ns: now,
                index: self.goal_index as u32,
            });
            self.goal_index += 1;
            self.plan_valid = false;
            self.no_path = false;
            self.last_request_ns = None;
            if self.goal_index >= self.goals.len() {
                self.complete = true;
            }
        }
    }

    fn needs_request(&self, now: Nanos) -> bool {
        let since = |t: Option<Nanos>| t.map(|t| now.saturating_sub(t));
        match since(self.last_request_ns) {
            None => true,
            Some(dt) if self.no_path => dt >= NO_PATH_RETRY_NS,
            Some(dt) => {
                !self.plan_valid && self.answered_seq < self.request_seq && dt >= REQUEST_RETRY_NS
            }
        }
    }
}
