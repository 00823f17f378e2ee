//! Differential-drive kinematics of a tracked base with a slip factor, the command limits the
//! base applies itself, and odometry integrated from the sprockets' angles.
//!
//! A track's ground speed is (1 - s) times its sprocket's surface speed r·ω (s the slip prior of
//! the robot file). Body twist: v = (v_l + v_r) / 2, ω = (v_r - v_l) / W (REP-103: x forward,
//! yaw counter-clockwise positive, so the right track runs faster in a left turn).

use hal::base::{Odometry, VelocityCommand};

/// Geometry of the tracks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackGeometry {
    /// Sprocket pitch radius, m.
    pub sprocket_radius_m: f64,
    /// Distance between the track centres, m.
    pub track_width_m: f64,
    /// Slip prior, 0..0.5.
    pub slip: f64,
}

impl TrackGeometry {
    /// Sprocket angular speeds (left, right), rad/s, for a body twist.
    pub fn sprocket_speeds(&self, cmd: VelocityCommand) -> (f64, f64) {
        let half = 0.5 * self.track_width_m * cmd.angular_radps;
        let k = 1.0 / ((1.0 - self.slip) * self.sprocket_radius_m);
        ((cmd.linear_mps - half) * k, (cmd.linear_mps + half) * k)
    }

    /// Body travel and heading change (ds, dθ) for sprocket angle increments (left, right), rad.
    pub fn body_increment(&self, d_left_rad: f64, d_right_rad: f64) -> (f64, f64) {
        let k = (1.0 - self.slip) * self.sprocket_radius_m;
        let (l, r) = (d_left_rad * k, d_right_rad * k);
        (0.5 * (l + r), (r - l) / self.track_width_m)
    }
}

/// Speed and acceleration limits applied to every command (the base's own, whatever the tasks
/// ask).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwistLimits {
    /// m/s.
    pub max_linear_mps: f64,
    /// rad/s.
    pub max_angular_radps: f64,
    /// m/s².
    pub max_linear_accel_mps2: f64,
    /// rad/s².
    pub max_angular_accel_radps2: f64,
}

/// A rate limiter on the commanded twist.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TwistRamp {
    /// The twist applied last.
    pub current: VelocityCommand,
}

impl TwistRamp {
    /// The twist to apply now, `dt_s` after the last: `goal` (non-finite: stop) clamped to the
    /// speed limits, reached no faster than the acceleration limits.
    pub fn step(&mut self, goal: VelocityCommand, l: &TwistLimits, dt_s: f64) -> VelocityCommand {
        let finite = goal.linear_mps.is_finite() && goal.angular_radps.is_finite();
        let goal = if finite { goal } else { VelocityCommand::STOP };
        let v = goal.linear_mps.clamp(-l.max_linear_mps, l.max_linear_mps);
        let w = goal
            .angular_radps
            .clamp(-l.max_angular_radps, l.max_angular_radps);
        let dv = l.max_linear_accel_mps2 * dt_s;
        let dw = l.max_angular_accel_radps2 * dt_s;
        let c = &mut self.current;
        c.linear_mps += (v - c.linear_mps).clamp(-dv, dv);
        c.angular_radps += (w - c.angular_radps).clamp(-dw, dw);
        *c
    }
}

/// Adds a body increment to `odom` (exact arc integration), heading kept in (-pi, pi].
pub fn integrate(odom: &mut Odometry, ds: f64, dtheta: f64) {
    let yaw0 = odom.yaw_rad;
    if dtheta.abs() < 1e-9 {
        let mid = yaw0 + 0.5 * dtheta;
        odom.x_m += ds * mid.cos();
        odom.y_m += ds * mid.sin();
    } else {
        let rho = ds / dtheta;
        odom.x_m += rho * ((yaw0 + dtheta).sin() - yaw0.sin());
        odom.y_m -= rho * ((yaw0 + dtheta).cos() - yaw0.cos());
    }
    odom.yaw_rad = hal::angle::wrap(yaw0 + dtheta);
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: TrackGeometry = TrackGeometry {
        sprocket_radius_m: 0.1,
        track_width_m: 0.5,
        slip: 0.2,
    };

    #[test]
    fn sprocket_speeds_and_body_increment_are_inverse() {
        let cmd = VelocityCommand {
            linear_mps: 0.8,
            angular_radps: -0.6,
        };
        let (l, r) = G.sprocket_speeds(cmd);
        // Left faster than right in a right turn; slip makes the sprockets spin faster.
        assert!(l > r && (l + r) * 0.5 * 0.1 * 0.8 - 0.8 < 1e-12);
        let (ds, dth) = G.body_increment(l, r);
        assert!((ds - 0.8).abs() < 1e-12 && (dth + 0.6).abs() < 1e-12);
    }

    #[test]
    fn a_full_circle_returns_to_the_start() {
        let mut o = Odometry::default();
        for _ in 0..1000 {
            integrate(
                &mut o,
                2.0 * core::f64::consts::PI / 1000.0,
                core::f64::consts::TAU / 1000.0,
            );
        }
        assert!(
            o.x_m.abs() < 1e-9 && o.y_m.abs() < 1e-9 && o.yaw_rad.abs() < 1e-9,
            "{o:?}"
        );
    }

    #[test]
    fn the_ramp_respects_limits_and_stops_on_nan() {
        let l = TwistLimits {
            max_linear_mps: 1.0,
            max_angular_radps: 1.0,
            max_linear_accel_mps2: 1.0,
            max_angular_accel_radps2: 2.0,
        };
        let mut r = TwistRamp::default();
        let goal = VelocityCommand {
            linear_mps: 5.0,
            angular_radps: -5.0,
        };
        let c = r.step(goal, &l, 0.1);
        assert!((c.linear_mps - 0.1).abs() < 1e-12 && (c.angular_radps + 0.2).abs() < 1e-12);
        for _ in 0..100 {
            r.step(goal, &l, 0.1);
        }
        assert_eq!(r.current.linear_mps, 1.0);
        let nan = VelocityCommand {
            linear_mps: f64::NAN,
            angular_radps: 0.0,
        };
        let c = r.step(nan, &l, 0.1);
        assert!((c.linear_mps - 0.9).abs() < 1e-12);
    }
}
