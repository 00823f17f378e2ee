//! `formation_goal`: the mission is complete once the last frame has been reached and every
//! robot rests within the mission's `formation.goal_tolerance_m` of its final slot.

use hal::point::PointState;
use ipc::SafeReasons;
use runtime::task::read_section;
use runtime::{
    BuildContext, ConfigIssue, Context, EventKind, Fault, GraphError, Input, InputList, Io, Output,
    PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use super::{HeldSetpoints, mission_formation};

/// The goal detector's section, with the mission's tolerance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalConfig {
    /// A robot slower than this is at rest, m/s.
    pub goal_speed_mps: f64,
    /// Within this distance of its final slot, m (the mission's `formation.goal_tolerance_m`).
    #[serde(default)]
    pub goal_tolerance_m: f64,
}

/// Detects the end of the mission.
pub struct FormationGoal {
    estimates: InputList<PointState>,
    setpoints: Input<HeldSetpoints>,
    guard: Input<SafeReasons>,
    complete_out: Output<bool>,
    complete: bool,
    tolerance_m: f64,
    speed_mps: f64,
}

impl Task for FormationGoal {
    const KIND: &'static str = "formation_goal";
    type Config = GoalConfig;

    fn configure(section: &toml::Table, ctx: &BuildContext<'_>) -> Result<GoalConfig, ConfigIssue> {
        let mut c: GoalConfig = read_section(section)?;
        crate::check::positive("goal_speed_mps", c.goal_speed_mps)?;
        c.goal_tolerance_m = mission_formation(ctx)?.goal_tolerance_m;
        Ok(c)
    }

    fn new(c: &GoalConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        Ok(Self {
            estimates: p.input_list("estimates")?,
            setpoints: p.input("setpoints")?,
            guard: p.input("guard")?,
            complete_out: p.output("complete"),
            complete: false,
            tolerance_m: c.goal_tolerance_m,
            speed_mps: c.goal_speed_mps,
        })
    }

    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let held = *io.read(self.setpoints)?;
        if held.motion_done && !self.complete && io.read(self.guard)?.is_empty() {
            let mut at_rest = true;
            for i in 0..self.estimates.len() {
                let e = *io.read_at(&self.estimates, i)?;
                let s = held.setpoints.get(i).copied().unwrap_or_default();
                at_rest &= (e.p[0] - s.p[0]).hypot(e.p[1] - s.p[1]) <= self.tolerance_m
                    && e.v[0].hypot(e.v[1]) <= self.speed_mps;
            }
            if at_rest {
                self.complete = true;
                cx.event(EventKind::GoalReached { index: 0 });
            }
        }
        io.write(self.complete_out, self.complete)
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        let _ = io.write(self.complete_out, self.complete);
    }
}
