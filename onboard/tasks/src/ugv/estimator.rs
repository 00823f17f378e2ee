//! `state_estimator`: the pose from odometry (the odom frame is the map frame at the start),
//! with its age, so the safety task can tell stale from fresh.

use hal::base::Odometry;
use hal::{Nanos, Reading};
use runtime::task::read_section;
use runtime::{
    BuildContext, ConfigIssue, Context, Fault, GraphError, Input, Io, Output, PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use super::EstimatedState;

/// The estimator's section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorConfig {
    /// Odometry older than this makes the estimate invalid, s.
    pub odometry_timeout_s: f64,
}

/// Keeps the last good odometry and judges its freshness.
pub struct StateEstimator {
    odometry: Input<Reading<Odometry>>,
    estimate: Output<EstimatedState>,
    last: EstimatedState,
    last_fresh_ns: Option<Nanos>,
    timeout_ns: Nanos,
}

impl Task for StateEstimator {
    const KIND: &'static str = "state_estimator";
    type Config = EstimatorConfig;

    fn configure(
        section: &toml::Table,
        _: &BuildContext<'_>,
    ) -> Result<EstimatorConfig, ConfigIssue> {
        let c: EstimatorConfig = read_section(section)?;
        crate::check::positive("odometry_timeout_s", c.odometry_timeout_s)?;
        Ok(c)
    }

    fn new(c: &EstimatorConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        Ok(Self {
            odometry: p.input("odometry")?,
            estimate: p.output("estimate"),
            last: EstimatedState::default(),
            last_fresh_ns: None,
            timeout_ns: hal::clock::secs_to_nanos(c.odometry_timeout_s),
        })
    }

    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let r = *io.read(self.odometry)?;
        let o = r.value;
        let finite = [o.x_m, o.y_m, o.yaw_rad, o.linear_mps, o.angular_radps]
            .iter()
            .all(|v| v.is_finite());
        if r.is_fresh() && finite {
            self.last = EstimatedState {
                x_m: o.x_m,
                y_m: o.y_m,
                yaw_rad: o.yaw_rad,
                linear_mps: o.linear_mps,
                angular_radps: o.angular_radps,
                valid: true,
            };
            self.last_fresh_ns = Some(r.stamp_ns.min(cx.now_ns));
        }
        self.last.valid = match self.last_fresh_ns {
            Some(t) => cx.now_ns.saturating_sub(t) <= self.timeout_ns,
            None => false,
        };
        io.write(self.estimate, self.last)
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        let _ = io.write(
            self.estimate,
            EstimatedState {
                valid: false,
                ..self.last
            },
        );
    }
}
