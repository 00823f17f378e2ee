//! `plan_client`: goals in order, plan requests, plan acceptance, and planner liveness.
//!
//! The planner is another process: it can be slow, die, or come back without memory of us. The
//! client pings it every `ping_period_s`; no answer within `planner_timeout_s` means it is lost
//! (the safety task stops the base); when it answers again the client asks anew.

use hal::Nanos;
use ipc::{Ping, Plan, PlanRequest, Pong, Pose2, plan_status};
use runtime::task::read_section;
use runtime::{
    BuildContext, ConfigIssue, Context, EventKind, Fault, GraphError, Input, Io, Output,
    PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use super::{ActivePlan, EstimatedState, GoalSpec, PlanStatus};

/// An unanswered request is sent again after this long (ours: twice a generous A* time on a
/// 100 m yard, and short enough that a lost message costs the robot little).
const REQUEST_RETRY_NS: Nanos = 1_000_000_000;

/// After "no path" the client asks again this often, in case the map changed.
const NO_PATH_RETRY_NS: Nanos = 2_000_000_000;

/// The plan client's section, with the goals of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanClientConfig {
    /// The planner silent for this long: lost, s.
    pub planner_timeout_s: f64,
    /// Ping period, s (shorter than the timeout).
    pub ping_period_s: f64,
    /// The goals, in order (from the mission, not the section).
    #[serde(default)]
    pub goals: Vec<GoalSpec>,
}

/// Goals, plans and planner liveness.
pub struct PlanClient {
    estimate: Input<EstimatedState>,
    plan_in: Input<Option<Plan>>,
    pong_in: Input<Option<Pong>>,
    request_out: Output<Option<PlanRequest>>,
    ping_out: Output<Option<Ping>>,
    plan_out: Output<ActivePlan>,
    status_out: Output<PlanStatus>,
    goals: Vec<GoalSpec>,
    goal_index: usize,
    complete: bool,
    request_seq: u64,
    last_request_ns: Option<Nanos>,
    /// The accepted plan's numbers (the plan itself lives in its output slot).
    plan_id: (u64, u64),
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

impl Task for PlanClient {
    const KIND: &'static str = "plan_client";
    type Config = PlanClientConfig;

    fn configure(
        section: &toml::Table,
        ctx: &BuildContext<'_>,
    ) -> Result<PlanClientConfig, ConfigIssue> {
        let mut c: PlanClientConfig = read_section(section)?;
        crate::check::positive("planner_timeout_s", c.planner_timeout_s)?;
        crate::check::positive("ping_period_s", c.ping_period_s)?;
        if c.ping_period_s >= c.planner_timeout_s {
            return Err(ConfigIssue::new(
                "ping_period_s",
                "must be shorter than planner_timeout_s",
            ));
        }
        if !c.goals.is_empty() {
            return Err(ConfigIssue::new(
                "goals",
                "come from the mission, not the robot file",
            ));
        }
        c.goals = ctx
            .goals
            .iter()
            .map(|g| GoalSpec {
                x: g.x,
                y: g.y,
                tolerance_m: g.tolerance_m,
            })
            .collect();
        Ok(c)
    }

    fn new(c: &PlanClientConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        let ns = hal::clock::secs_to_nanos;
        Ok(Self {
            estimate: p.input("estimate")?,
            plan_in: p.input("plan")?,
            pong_in: p.input("pong")?,
            request_out: p.output("request"),
            ping_out: p.output("ping"),
            plan_out: p.output("plan"),
            status_out: p.output("status"),
            complete: c.goals.is_empty(),
            goals: c.goals.clone(),
            goal_index: 0,
            request_seq: 0,
            last_request_ns: None,
            plan_id: (0, 0),
            plan_valid: false,
            no_path: false,
            answered_seq: 0,
            ping_seq: 0,
            last_ping_ns: None,
            last_pong_ns: None,
            alive: true,
            timeout_ns: ns(c.planner_timeout_s),
            ping_period_ns: ns(c.ping_period_s),
        })
    }

    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let now = cx.now_ns;
        let est = *io.read(self.estimate)?;
        let pong = *io.read(self.pong_in)?;
        self.update_liveness(pong, now);
        let mut request = None;
        let mut ping = None;
        {
            let plan = io.read(self.plan_in)?;
            if let Some(plan) = plan.as_ref() {
                self.accept(plan, cx, io)?;
            }
        }
        self.check_goal(&est, cx);
        if !self.complete {
            if self
                .last_ping_ns
                .is_none_or(|t| now.saturating_sub(t) >= self.ping_period_ns)
            {
                self.ping_seq += 1;
                self.last_ping_ns = Some(now);
                ping = Some(Ping {
                    seq: self.ping_seq,
                    stamp_ns: now,
                });
            }
            if self.alive && est.valid && self.needs_request(now) {
                self.request_seq += 1;
                self.last_request_ns = Some(now);
                let g = self.current_goal();
                request = Some(PlanRequest {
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
        io.write(self.request_out, request)?;
        io.write(self.ping_out, ping)?;
        let valid = self.plan_valid && !self.complete;
        if io.peek(self.plan_out)?.valid != valid {
            io.modify(self.plan_out)?.valid = valid;
        }
        io.write(self.status_out, self.status())
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        let _ = io.write(self.request_out, None);
        let _ = io.write(self.ping_out, None);
        if let Ok(mut p) = io.modify(self.plan_out) {
            p.valid = false;
        }
        let _ = io.write(
            self.status_out,
            PlanStatus {
                planner_alive: false,
                ..self.status()
            },
        );
    }
}

impl PlanClient {
    /// The goal being driven to (the last one once complete).
    fn current_goal(&self) -> GoalSpec {
        let i = self.goal_index.min(self.goals.len().saturating_sub(1));
        self.goals.get(i).copied().unwrap_or_default()
    }

    fn status(&self) -> PlanStatus {
        PlanStatus {
            goal: self.current_goal(),
            goal_index: self.goal_index as u32,
            complete: self.complete,
            planner_alive: self.alive,
            no_path: self.no_path,
            operator_lost: false,
        }
    }

    fn update_liveness(&mut self, pong: Option<Pong>, now: Nanos) {
        // The planner gets one timeout of grace from the first cycle.
        let mut last = *self.last_pong_ns.get_or_insert(now);
        if let Some(p) = pong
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

    fn accept(&mut self, plan: &Plan, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        if plan.request_seq != self.request_seq || plan.request_seq == 0 {
            return Ok(()); // an answer to an older goal or start
        }
        if self.answered_seq == plan.request_seq
            && self.plan_valid
            && plan.plan_seq <= self.plan_id.1
        {
            return Ok(()); // a duplicate
        }
        self.answered_seq = plan.request_seq;
        match plan.status {
            plan_status::OK | plan_status::START_BLOCKED if plan.len > 0 => {
                io.modify(self.plan_out)?.plan = *plan;
                self.plan_id = (plan.request_seq, plan.plan_seq);
                self.plan_valid = true;
                self.no_path = false;
                cx.event(EventKind::PlanAccepted {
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
        Ok(())
    }

    fn check_goal(&mut self, est: &EstimatedState, cx: &mut Context<'_>) {
        if self.complete || !est.valid {
            return;
        }
        let g = self.current_goal();
        if (est.x_m - g.x).hypot(est.y_m - g.y) <= g.tolerance_m {
            cx.event(EventKind::GoalReached {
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
