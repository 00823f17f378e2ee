//! `ugv_safety`: decides the safe state (base stopped) from stale odometry, a lost planner or
//! operator, repeated overruns, no path, or a base fault, reports every change, and gates the
//! follower's command: the base only ever receives this task's `command`.

use hal::ErrorKind;
use hal::base::VelocityCommand;
use ipc::{SafeReason, SafeReasons};
use runtime::task::read_section;
use runtime::{
    BuildContext, ConfigIssue, Context, EventKind, Fault, GraphError, Input, Io, LoopHealth,
    Output, PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use super::{EstimatedState, PlanStatus};

/// The safety task's section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// Consecutive deadline misses before the safe state.
    pub overrun_limit: u32,
}

/// The safety supervisor.
pub struct UgvSafety {
    estimate: Input<EstimatedState>,
    plan: Input<PlanStatus>,
    command_in: Input<VelocityCommand>,
    health: Input<LoopHealth>,
    base_fault: Input<Option<ErrorKind>>,
    command: Output<VelocityCommand>,
    reasons_out: Output<SafeReasons>,
    reasons: SafeReasons,
    overrun_limit: u32,
}

impl Task for UgvSafety {
    const KIND: &'static str = "ugv_safety";
    type Config = SafetyConfig;

    fn configure(section: &toml::Table, _: &BuildContext<'_>) -> Result<SafetyConfig, ConfigIssue> {
        let c: SafetyConfig = read_section(section)?;
        if c.overrun_limit == 0 {
            return Err(ConfigIssue::new("overrun_limit", "must be at least 1"));
        }
        Ok(c)
    }

    fn new(c: &SafetyConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        Ok(Self {
            estimate: p.input("estimate")?,
            plan: p.input("plan")?,
            command_in: p.input("command")?,
            health: p.input("health")?,
            base_fault: p.input("base_fault")?,
            command: p.output("command"),
            reasons_out: p.output("reasons"),
            reasons: SafeReasons::NONE,
            overrun_limit: c.overrun_limit,
        })
    }

    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let est = *io.read(self.estimate)?;
        let plan = *io.read(self.plan)?;
        let health = *io.read(self.health)?;
        let mut r = SafeReasons::NONE;
        if !est.valid {
            r.insert(SafeReason::Odometry);
        }
        if !plan.planner_alive {
            r.insert(SafeReason::PlannerLost);
        }
        if plan.operator_lost {
            r.insert(SafeReason::OperatorLost);
        }
        if health.overrun_streak >= self.overrun_limit {
            r.insert(SafeReason::Overrun);
        }
        if plan.no_path {
            r.insert(SafeReason::NoPath);
        }
        if health.faulted_tasks != 0 {
            r.insert(SafeReason::TaskFault);
        }
        if let Some(kind) = *io.read(self.base_fault)? {
            r.insert(SafeReason::DeviceFault);
            // What the base's error says, by name (the CANopen base's faults map to these).
            match kind {
                ErrorKind::Disconnected | ErrorKind::Timeout => r.insert(SafeReason::LinkLost),
                ErrorKind::DeviceFault => r.insert(SafeReason::DriveFault),
                ErrorKind::InvalidData => r.insert(SafeReason::BusErrors),
                _ => {}
            }
            cx.event(EventKind::DeviceFault { kind });
        }
        self.report(r, cx);
        let cmd = *io.read(self.command_in)?;
        let stop = !r.is_empty()
            || plan.complete
            || !cmd.linear_mps.is_finite()
            || !cmd.angular_radps.is_finite();
        io.write(self.command, if stop { VelocityCommand::STOP } else { cmd })?;
        io.write(self.reasons_out, r)
    }

    fn safe_output(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let mut r = self.reasons;
        r.insert(SafeReason::TaskFault);
        self.report(r, cx);
        let _ = io.write(self.command, VelocityCommand::STOP);
        let _ = io.write(self.reasons_out, r);
    }
}

impl UgvSafety {
    fn report(&mut self, r: SafeReasons, cx: &mut Context<'_>) {
        if r != self.reasons {
            cx.event(if r.is_empty() {
                EventKind::SafeStateLeft
            } else {
                EventKind::SafeStateEntered { reasons: r }
            });
        }
        self.reasons = r;
    }
}
