//! `formation_guard`: a stale measurement of any robot, a starved setpoint feed or a bad frame
//! puts every robot in the safe state (the trackers brake); every change is reported.

use hal::point::PointState;
use hal::{Nanos, Reading, Status};
use ipc::{SafeReason, SafeReasons};
use runtime::task::read_section;
use runtime::{
    BuildContext, ConfigIssue, Context, EventKind, Fault, GraphError, Input, InputList, Io, Output,
    PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use super::{HeldSetpoints, MAX_ROBOTS, SetpointFrame};

/// The guard's section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuardConfig {
    /// A robot measurement older than this puts every robot in the safe state, s.
    pub reading_timeout_s: f64,
}

/// The formation's safety supervisor.
pub struct FormationGuard {
    due: Input<bool>,
    frame: Input<Option<SetpointFrame>>,
    setpoints: Input<HeldSetpoints>,
    states: InputList<Reading<PointState>>,
    reasons_out: Output<SafeReasons>,
    last_fresh_ns: [Option<Nanos>; MAX_ROBOTS],
    timeout_ns: Nanos,
    last: SafeReasons,
}

impl Task for FormationGuard {
    const KIND: &'static str = "formation_guard";
    type Config = GuardConfig;

    fn configure(section: &toml::Table, _: &BuildContext<'_>) -> Result<GuardConfig, ConfigIssue> {
        let c: GuardConfig = read_section(section)?;
        crate::check::positive("reading_timeout_s", c.reading_timeout_s)?;
        Ok(c)
    }

    fn new(c: &GuardConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        let states = super::robot_states(p)?;
        Ok(Self {
            due: p.input("due")?,
            frame: p.input("frame")?,
            setpoints: p.input("setpoints")?,
            states,
            reasons_out: p.output("reasons"),
            last_fresh_ns: [None; MAX_ROBOTS],
            timeout_ns: hal::clock::secs_to_nanos(c.reading_timeout_s),
            last: SafeReasons::NONE,
        })
    }

    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let m = self.states.len();
        for i in 0..m {
            let r = *io.read_at(&self.states, i)?;
            if r.status == Status::Fresh
                && r.value.p.iter().chain(&r.value.v).all(|x| x.is_finite())
            {
                self.last_fresh_ns[i] = Some(r.stamp_ns);
            }
        }
        let held = *io.read(self.setpoints)?;
        let mut reasons = SafeReasons::NONE;
        let stale = self.last_fresh_ns[..m]
            .iter()
            .any(|t| t.is_none_or(|t| cx.now_ns.saturating_sub(t) > self.timeout_ns));
        if stale {
            reasons.insert(SafeReason::Odometry);
        }
        if *io.read(self.due)? && io.read(self.frame)?.is_none() && !held.motion_done {
            reasons.insert(SafeReason::SetpointFeed);
        }
        if held.bad_frame {
            reasons.insert(SafeReason::BadSetpoint);
        }
        self.report(reasons, cx);
        io.write(self.reasons_out, reasons)
    }

    fn safe_output(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let mut r = self.last;
        r.insert(SafeReason::TaskFault);
        self.report(r, cx);
        let _ = io.write(self.reasons_out, r);
    }
}

impl FormationGuard {
    fn report(&mut self, r: SafeReasons, cx: &mut Context<'_>) {
        if r != self.last {
            cx.event(if r.is_empty() {
                EventKind::SafeStateLeft
            } else {
                EventKind::SafeStateEntered { reasons: r }
            });
            self.last = r;
        }
    }
}
