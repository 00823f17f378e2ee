//! `slot_tracker`: one robot's slot, feed-forward acceleration plus PD on its position and
//! velocity errors; when the guard holds a reason, it brakes instead (cancels its estimated
//! velocity within 1/kd seconds, saturated).

use hal::point::PointState;
use hal::{Reading, Status};
use ipc::SafeReasons;
use runtime::task::read_section;
use runtime::{
    BuildContext, ConfigIssue, Context, Fault, GraphError, Input, Io, Output, PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use super::{HeldSetpoints, MAX_ROBOTS, clamp_norm, mission_formation};

/// The tracker's section (`robot`), with the gains of the mission and the robot's limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackerConfig {
    /// Which slot of the formation this robot tracks.
    pub robot: usize,
    /// Position gain, 1/s² (the mission's `formation.kp`).
    #[serde(default)]
    pub kp: f64,
    /// Velocity gain, 1/s (the mission's `formation.kd`).
    #[serde(default)]
    pub kd: f64,
    /// Largest commanded acceleration, m/s² (the robot's `limits.max_linear_accel_mps2`).
    #[serde(default)]
    pub max_accel_mps2: f64,
}

/// Tracks one slot.
pub struct SlotTracker {
    state: Input<Reading<PointState>>,
    setpoints: Input<HeldSetpoints>,
    guard: Input<SafeReasons>,
    accel_out: Output<[f64; 2]>,
    estimate_out: Output<PointState>,
    robot: usize,
    estimate: PointState,
    kp: f64,
    kd: f64,
    max_accel: f64,
}

impl Task for SlotTracker {
    const KIND: &'static str = "slot_tracker";
    type Config = TrackerConfig;

    fn configure(
        section: &toml::Table,
        ctx: &BuildContext<'_>,
    ) -> Result<TrackerConfig, ConfigIssue> {
        let mut c: TrackerConfig = read_section(section)?;
        let f = mission_formation(ctx)?;
        if c.robot >= f.offsets.len().min(MAX_ROBOTS) {
            return Err(ConfigIssue::new(
                "robot",
                format!(
                    "is not a slot of the formation: the mission has {} offsets",
                    f.offsets.len()
                ),
            ));
        }
        c.kp = f.kp;
        c.kd = f.kd;
        c.max_accel_mps2 = ctx.robot.limits.max_linear_accel_mps2;
        Ok(c)
    }

    fn new(c: &TrackerConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        Ok(Self {
            state: p.input("state")?,
            setpoints: p.input("setpoints")?,
            guard: p.input("guard")?,
            accel_out: p.output("accel"),
            estimate_out: p.output("estimate"),
            robot: c.robot.min(MAX_ROBOTS - 1),
            estimate: PointState::default(),
            kp: c.kp,
            kd: c.kd,
            max_accel: c.max_accel_mps2,
        })
    }

    fn process(&mut self, _: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let r = *io.read(self.state)?;
        if r.status == Status::Fresh && r.value.p.iter().chain(&r.value.v).all(|x| x.is_finite()) {
            self.estimate = r.value;
        }
        let held = io.read(self.setpoints)?;
        let sp = &held.setpoints[self.robot];
        let est = &self.estimate;
        let a = if io.read(self.guard)?.is_empty() {
            clamp_norm(
                [
                    sp.a[0] + self.kp * (sp.p[0] - est.p[0]) + self.kd * (sp.v[0] - est.v[0]),
                    sp.a[1] + self.kp * (sp.p[1] - est.p[1]) + self.kd * (sp.v[1] - est.v[1]),
                ],
                self.max_accel,
            )
        } else {
            self.brake()
        };
        io.write(self.accel_out, a)?;
        io.write(self.estimate_out, self.estimate)
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        let _ = io.write(self.accel_out, self.brake());
        let _ = io.write(self.estimate_out, self.estimate);
    }
}

impl SlotTracker {
    fn brake(&self) -> [f64; 2] {
        let v = self.estimate.v;
        clamp_norm([-self.kd * v[0], -self.kd * v[1]], self.max_accel)
    }
}
