//! The safety supervisor: decides the safe state (base stopped) from stale odometry, a lost
//! planner, repeated overruns, no path, or a base fault, and reports every change.

use hal::base::VelocityCommand;
use ipc::safe_reason;

use super::plan_client::PlanClient;
use super::{EstimatedState, UgvInputs, UgvOutputs, UgvTaskConfig};
use crate::events::{EventBuffer, LoopEvent};

/// The safety supervisor.
pub struct Safety {
    reasons: u32,
    overrun_limit: u32,
}

impl Safety {
    /// A supervisor for `config`.
    pub fn new(config: &UgvTaskConfig) -> Self {
        Self {
            reasons: 0,
            overrun_limit: config.overrun_limit,
        }
    }

    /// Current safe-state reasons (0: none).
    pub fn reasons(&self) -> u32 {
        self.reasons
    }

    /// One cycle: overrides the command with a stop when any reason holds.
    pub fn process(
        &mut self,
        input: &UgvInputs,
        est: &EstimatedState,
        client: &PlanClient,
        out: &mut UgvOutputs,
        events: &mut EventBuffer,
    ) {
        let mut r = 0;
        if !est.valid {
            r |= safe_reason::ODOMETRY;
        }
        if !client.planner_alive() {
            r |= safe_reason::PLANNER_LOST;
        }
        if input.overrun_streak >= self.overrun_limit {
            r |= safe_reason::OVERRUN;
        }
        if client.no_path() {
            r |= safe_reason::NO_PATH;
        }
        if let Some(kind) = input.base_fault {
            r |= safe_reason::BASE_FAULT;
            events.push(LoopEvent::BaseFault {
                at_ns: input.now_ns,
                kind,
            });
        }
        if r != self.reasons {
            if r == 0 {
                events.push(LoopEvent::SafeStateLeft {
                    at_ns: input.now_ns,
                });
            } else {
                events.push(LoopEvent::SafeStateEntered {
                    at_ns: input.now_ns,
                    reasons: r,
                });
            }
        }
        self.reasons = r;
        if r != 0
            || client.complete()
            || !out.command.linear_mps.is_finite()
            || !out.command.angular_radps.is_finite()
        {
            out.command = VelocityCommand::STOP;
        }
    }
}
