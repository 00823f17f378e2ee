//! `ugv_state`: the robot state published every cycle for the planners and the operator
//! station: the estimated pose, the current goal, the safe-state reasons, mission completion.

use ipc::{Point2, Pose2, RobotState, SafeReasons};
use runtime::{
    BuildContext, ConfigIssue, Context, Fault, GraphError, Input, Io, Output, PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use super::{EstimatedState, PlanStatus};

/// Nothing to configure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateConfig {}

/// Assembles the robot state.
pub struct RobotStateReport {
    estimate: Input<EstimatedState>,
    plan: Input<PlanStatus>,
    safety: Input<SafeReasons>,
    state: Output<Option<RobotState>>,
}

impl Task for RobotStateReport {
    const KIND: &'static str = "ugv_state";
    type Config = StateConfig;

    fn configure(section: &toml::Table, _: &BuildContext<'_>) -> Result<StateConfig, ConfigIssue> {
        runtime::task::read_section(section)
    }

    fn new(_: &StateConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        Ok(Self {
            estimate: p.input("estimate")?,
            plan: p.input("plan")?,
            safety: p.input("safety")?,
            state: p.output("state"),
        })
    }

    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let est = *io.read(self.estimate)?;
        let plan = *io.read(self.plan)?;
        let safety = *io.read(self.safety)?;
        io.write(
            self.state,
            Some(RobotState {
                stamp_ns: cx.now_ns,
                cycle: cx.cycle,
                pose: Pose2 {
                    x: est.x_m,
                    y: est.y_m,
                    yaw: est.yaw_rad,
                },
                linear_mps: est.linear_mps,
                angular_radps: est.angular_radps,
                goal: Point2 {
                    x: plan.goal.x,
                    y: plan.goal.y,
                },
                goal_index: plan.goal_index,
                safe_state: safety.0,
                mission_complete: u32::from(plan.complete),
                reserved: 0,
            }),
        )
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        let _ = io.write(self.state, None);
    }
}
