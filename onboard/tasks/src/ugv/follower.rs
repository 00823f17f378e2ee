//! `path_follower`: pure pursuit on the plan's waypoints, turning in place when the path lies
//! behind, slowing for curvature and for the goal, within the acceleration limits.

use hal::Nanos;
use hal::base::VelocityCommand;
use ipc::Point2;
use runtime::task::read_section;
use runtime::{
    BuildContext, ConfigIssue, Context, Fault, GraphError, Input, Io, Output, PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use super::{ActivePlan, BaseLimits, EstimatedState, WithLimits, ramp};

/// Heading error beyond which the base turns in place rather than arcs (ours: above 60° an arc
/// of a pure-pursuit look-ahead would swing the body wide into the inflated margin).
const TURN_IN_PLACE_RAD: f64 = core::f64::consts::FRAC_PI_3;

/// Gain of the in-place turn, 1/s.
const TURN_GAIN: f64 = 2.0;

/// The longest pure-pursuit look-ahead, m.
const MAX_LOOKAHEAD_M: f64 = 20.0;

/// How many segments ahead the closest-point search looks (bounds the work per cycle).
const SEARCH_WINDOW: usize = 40;

/// The follower's section; the limits come from the robot file's `[limits]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FollowerSection {
    /// Pure-pursuit look-ahead, m.
    pub lookahead_m: f64,
}

/// The follower's resolved configuration (recorded).
pub type FollowerConfig = WithLimits<FollowerSection>;

/// Pure-pursuit follower.
pub struct PathFollower {
    estimate: Input<EstimatedState>,
    plan: Input<ActivePlan>,
    command: Output<VelocityCommand>,
    /// (request, plan) numbers of the plan followed: a restarted planner counts plans from 1
    /// again, so the plan number alone does not identify a plan.
    plan_id: (u64, u64),
    segment: usize,
    last_cmd: VelocityCommand,
    last_ns: Option<Nanos>,
    lookahead_m: f64,
    limits: BaseLimits,
}

impl Task for PathFollower {
    const KIND: &'static str = "path_follower";
    type Config = FollowerConfig;

    fn configure(
        section: &toml::Table,
        ctx: &BuildContext<'_>,
    ) -> Result<FollowerConfig, ConfigIssue> {
        let s: FollowerSection = read_section(section)?;
        // A look-ahead beyond tens of metres turns every path into a straight line to its end.
        crate::check::within("lookahead_m", s.lookahead_m, 0.01, MAX_LOOKAHEAD_M)?;
        Ok(WithLimits {
            section: s,
            limits: ctx.robot.limits,
        })
    }

    fn new(c: &FollowerConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        Ok(Self {
            estimate: p.input("estimate")?,
            plan: p.input("plan")?,
            command: p.output("command"),
            plan_id: (0, 0),
            segment: 0,
            last_cmd: VelocityCommand::STOP,
            last_ns: None,
            lookahead_m: c.section.lookahead_m,
            limits: c.limits,
        })
    }

    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let now = cx.now_ns;
        let est = *io.read(self.estimate)?;
        let dt = self
            .last_ns
            .map(|t| now.saturating_sub(t) as f64 * 1e-9)
            .unwrap_or(0.0);
        self.last_ns = Some(now);
        let desired = {
            let active = io.read(self.plan)?;
            match active.get() {
                Some(plan) if est.valid => {
                    if (plan.request_seq, plan.plan_seq) != self.plan_id {
                        self.plan_id = (plan.request_seq, plan.plan_seq);
                        self.segment = 0;
                    }
                    self.pursue(&est, plan.path())
                }
                _ => VelocityCommand::STOP,
            }
        };
        let cmd = ramp(&self.limits, self.last_cmd, desired, dt);
        self.last_cmd = cmd;
        io.write(self.command, cmd)
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        self.last_cmd = VelocityCommand::STOP;
        let _ = io.write(self.command, VelocityCommand::STOP);
    }
}

impl PathFollower {
    fn pursue(&mut self, est: &EstimatedState, path: &[Point2]) -> VelocityCommand {
        let Some(last) = path.last() else {
            return VelocityCommand::STOP;
        };
        let (x, y) = (est.x_m, est.y_m);
        // Closest segment, searching forward only: progress along the path never goes back.
        let mut best = (f64::INFINITY, self.segment, 0.0);
        let end = (self.segment + SEARCH_WINDOW).min(path.len().saturating_sub(1));
        for i in self.segment..end {
            let (d, t) = project(path[i], path[i + 1], x, y);
            if d < best.0 {
                best = (d, i, t);
            }
        }
        self.segment = best.1;
        let target = self.lookahead_point(path, best.1, best.2);
        let to_goal = (last.x - x).hypot(last.y - y);
        let alpha = hal::angle::diff((target.y - y).atan2(target.x - x), est.yaw_rad);
        if alpha.abs() > TURN_IN_PLACE_RAD {
            return VelocityCommand {
                linear_mps: 0.0,
                angular_radps: (TURN_GAIN * alpha).clamp(
                    -self.limits.max_angular_radps,
                    self.limits.max_angular_radps,
                ),
            };
        }
        let ld = (target.x - x).hypot(target.y - y).max(1e-3);
        let curvature = 2.0 * alpha.sin() / ld;
        // Slow for the goal so the base can stop on it: v <= sqrt(2 a d).
        let v_goal = (2.0 * self.limits.max_linear_accel_mps2 * to_goal).sqrt();
        let mut v = self.limits.max_linear_mps.min(v_goal);
        if (v * curvature).abs() > self.limits.max_angular_radps {
            v = self.limits.max_angular_radps / curvature.abs();
        }
        VelocityCommand {
            linear_mps: v,
            angular_radps: v * curvature,
        }
    }

    fn lookahead_point(&self, path: &[Point2], seg: usize, t: f64) -> Point2 {
        let (a, b) = (path[seg], path[(seg + 1).min(path.len() - 1)]);
        let mut p = Point2 {
            x: a.x + t * (b.x - a.x),
            y: a.y + t * (b.y - a.y),
        };
        let mut left = self.lookahead_m;
        let mut i = seg + 1;
        while i < path.len() {
            let q = path[i];
            let d = (q.x - p.x).hypot(q.y - p.y);
            if d >= left {
                let f = left / d;
                return Point2 {
                    x: p.x + f * (q.x - p.x),
                    y: p.y + f * (q.y - p.y),
                };
            }
            left -= d;
            p = q;
            i += 1;
        }
        p
    }
}

/// Distance from (x, y) to segment a-b and the parameter of the closest point.
fn project(a: Point2, b: Point2, x: f64, y: f64) -> (f64, f64) {
    let (dx, dy) = (b.x - a.x, b.y - a.y);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((x - a.x) * dx + (y - a.y) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((x - a.x - t * dx).hypot(y - a.y - t * dy), t)
}
