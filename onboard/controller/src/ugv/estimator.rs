//! State estimation: the pose from odometry (the odom frame is the map frame at the start), with
//! its age, so the safety task can tell stale from fresh.

use hal::Nanos;

use super::{UgvInputs, UgvTaskConfig};

/// The estimated state of the base.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimatedState {
    /// x, m.
    pub x_m: f64,
    /// y, m.
    pub y_m: f64,
    /// Heading, rad.
    pub yaw_rad: f64,
    /// Forward speed, m/s.
    pub linear_mps: f64,
    /// Yaw rate, rad/s.
    pub angular_radps: f64,
    /// A fresh, finite odometry reading has been seen within the odometry timeout.
    pub valid: bool,
}

/// Keeps the last good odometry and judges its freshness.
pub struct StateEstimator {
    last: EstimatedState,
    last_fresh_ns: Option<Nanos>,
    timeout_ns: Nanos,
}

impl StateEstimator {
    /// A new estimator with nothing seen yet.
    pub fn new(config: &UgvTaskConfig) -> Self {
        Self {
            last: EstimatedState::default(),
            last_fresh_ns: None,
            timeout_ns: config.odometry_timeout_ns,
        }
    }

    /// The latest estimate.
    pub fn last(&self) -> EstimatedState {
        self.last
    }

    /// Takes this cycle's odometry.
    pub fn process(&mut self, input: &UgvInputs) -> EstimatedState {
        let o = input.odometry.value;
        let finite = [o.x_m, o.y_m, o.yaw_rad, o.linear_mps, o.angular_radps]
            .iter()
            .all(|v| v.is_finite());
        if input.odometry.is_fresh() && finite {
            self.last = EstimatedState {
                x_m: o.x_m,
                y_m: o.y_m,
                yaw_rad: o.yaw_rad,
                linear_mps: o.linear_mps,
                angular_radps: o.angular_radps,
                valid: true,
            };
            self.last_fresh_ns = Some(input.odometry.stamp_ns.min(input.now_ns));
        }
        self.last.valid = match self.last_fresh_ns {
            Some(t) => input.now_ns.saturating_sub(t) <= self.timeout_ns,
            None => false,
        };
        self.last
    }
}
