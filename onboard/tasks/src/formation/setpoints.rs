//! `formation_setpoints`: takes this period's frame; before the motion each robot holds where it
//! stands, the mean of its fresh measurements so far (a robot at rest that chased its first,
//! noisy, measurement would start the motion that far from its slot). A frame with non-finite
//! numbers is ignored and flagged.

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
    /// Sum and count of robot i's fresh, finite positions while holding the start.
    held_sum: [[f64; 2]; MAX_ROBOTS],
    held_n: [u32; MAX_ROBOTS],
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
            held_sum: [[0.0; 2]; MAX_ROBOTS],
            held_n: [0; MAX_ROBOTS],
            holding_start: true,
        })
    }

    fn process(&mut self, _: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let m = self.states.len();
        for i in 0..m {
            let r = *io.read_at(&self.states, i)?;
            let good = r.status == Status::Fresh
                && r.value.p.iter().chain(&r.value.v).all(|x| x.is_finite());
            if self.holding_start && good && self.held_n[i] < u32::MAX {
                let (sum, n) = (&mut self.held_sum[i], &mut self.held_n[i]);
                sum[0] += r.value.p[0];
                sum[1] += r.value.p[1];
                *n += 1;
                let k = f64::from(*n);
                self.held.setpoints[i] = Setpoint {
                    p: [sum[0] / k, sum[1] / k],
                    ..Setpoint::default()
                };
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
