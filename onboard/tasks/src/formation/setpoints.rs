//! `formation_setpoints`: takes this period's frame; before the motion each robot holds where
//! it was first measured. A frame with non-finite numbers is ignored and flagged.

use hal::point::PointState;
use hal::{Reading, Status};
use runtime::{
    BuildContext, ConfigIssue, Context, Fault, GraphError, Input, InputList, Io, Output,
    PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use super::{HeldSetpoints, MAX_ROBOTS, Setpoint, SetpointFrame};

/// Nothing to configure: the robots are the `states` list.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetpointsConfig {}

/// Holds the setpoints.
pub struct FormationSetpoints {
    frame: Input<Option<SetpointFrame>>,
    states: InputList<Reading<PointState>>,
    held_out: Output<HeldSetpoints>,
    held: HeldSetpoints,
    /// Robot i has had a fresh, finite measurement before this cycle.
    seen: [bool; MAX_ROBOTS],
    holding_start: bool,
}

impl Task for FormationSetpoints {
    const KIND: &'static str = "formation_setpoints";
    type Config = SetpointsConfig;

    fn configure(
        section: &toml::Table,
        _: &BuildContext<'_>,
    ) -> Result<SetpointsConfig, ConfigIssue> {
        runtime::task::read_section(section)
    }

    fn new(_: &SetpointsConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        let states = super::robot_states(p)?;
        Ok(Self {
            frame: p.input("frame")?,
            states,
            held_out: p.output("held"),
            held: HeldSetpoints::default(),
            seen: [false; MAX_ROBOTS],
            holding_start: true,
        })
    }

    fn process(&mut self, _: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let m = self.states.len();
        for i in 0..m {
            let r = *io.read_at(&self.states, i)?;
            if self.holding_start && !self.seen[i] && r.is_fresh() {
                self.held.setpoints[i] = Setpoint {
                    p: r.value.p,
                    ..Setpoint::default()
                };
            }
            if r.status == Status::Fresh
                && r.value.p.iter().chain(&r.value.v).all(|x| x.is_finite())
            {
                self.seen[i] = true;
            }
        }
        self.held.bad_frame = false;
        if let Some(f) = *io.read(self.frame)? {
            let finite = f.setpoints[..m]
                .iter()
                .all(|s| s.p.iter().chain(&s.v).chain(&s.a).all(|x| x.is_finite()));
            if finite {
                self.holding_start = false;
                self.held.setpoints = f.setpoints;
                self.held.frame_index = f.index;
                self.held.path_time_s = f.path_time_s;
                self.held.schedule_lag_s = f.schedule_lag_s;
                if f.last {
                    self.held.motion_done = true;
                }
            } else {
                self.held.bad_frame = true;
            }
        }
        io.write(self.held_out, self.held)
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        // Keep the setpoints held; the guard sees the flag and brakes.
        let _ = io.write(
            self.held_out,
            HeldSetpoints {
                bad_frame: true,
                ..self.held
            },
        );
    }
}
