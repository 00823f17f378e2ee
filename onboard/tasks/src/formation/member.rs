//! `formation_member_state`: one robot of a distributed formation tells the team's coordinator
//! where it is (through its bridge): the measured position and velocity on the team's mission
//! clock, the slot setpoint it tracks, the guard's reasons, and whether it is done.

use hal::Reading;
use hal::point::PointState;
use ipc::{FormationMemberState, SafeReasons};
use runtime::{
    BuildContext, ConfigIssue, Context, Fault, GraphError, Input, Io, Output, PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use super::HeldSetpoints;

/// Nothing to configure: the robot is slot 0 of its own graph (the Zenoh key names it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MemberStateConfig {}

/// Assembles the member's state.
pub struct FormationMemberReport {
    state: Input<Reading<PointState>>,
    setpoints: Input<HeldSetpoints>,
    guard: Input<SafeReasons>,
    complete: Input<bool>,
    out: Output<Option<FormationMemberState>>,
}

impl Task for FormationMemberReport {
    const KIND: &'static str = "formation_member_state";
    type Config = MemberStateConfig;

    fn configure(
        section: &toml::Table,
        _: &BuildContext<'_>,
    ) -> Result<MemberStateConfig, ConfigIssue> {
        runtime::task::read_section(section)
    }

    fn new(_: &MemberStateConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        Ok(Self {
            state: p.input("state")?,
            setpoints: p.input("setpoints")?,
            guard: p.input("guard")?,
            complete: p.input("complete")?,
            out: p.output("state"),
        })
    }

    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let r = *io.read(self.state)?;
        let held = *io.read(self.setpoints)?;
        let guard = *io.read(self.guard)?;
        let complete = *io.read(self.complete)?;
        io.write(
            self.out,
            Some(FormationMemberState {
                stamp_ns: r.stamp_ns,
                cycle: cx.cycle,
                p: r.value.p,
                v: r.value.v,
                setpoint: held.setpoints[0].p,
                frame_index: held.frame_index,
                safe_state: guard.0,
                moving: u32::from(held.frame_index > 0 || held.motion_done),
                complete: u32::from(complete),
                fresh: u32::from(r.is_fresh()),
            }),
        )
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        // A task that faulted publishes nothing rather than a state it could not make: the
        // coordinator counts the silence.
        let _ = io.write(self.out, None);
    }
}
