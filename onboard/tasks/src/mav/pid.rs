//! The x, y servo controller of §IV-B: a PID on the error between the object's CoG and the
//! gripper, whose output Δx, Δy is added to the MAV's position. The output is saturated and the
//! integral is conditionally frozen while it is (anti-windup), per axis pair: the output's
//! norm is limited so the direction of travel is kept.

use serde::{Deserialize, Serialize};

/// Gains and limits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidConfig {
    /// Proportional gain (Δ per metre of error).
    pub kp: f64,
    /// Integral gain, 1/s.
    pub ki: f64,
    /// Derivative gain, s.
    pub kd: f64,
    /// Largest |Δ|, m.
    pub max_step_m: f64,
    /// Largest |integral term|, m.
    pub max_integral_m: f64,
}

impl Default for PidConfig {
    /// Ours: the autopilot's position loop follows the shifted setpoint at about 1 1/s; an
    /// outer gain of 2 doubles the stiffness against gusts without oscillating on 20 Hz
    /// detections, and the integral removes a steady offset (wind, the mount's calibration).
    fn default() -> Self {
        Self {
            kp: 2.0,
            ki: 1.0,
            kd: 0.1,
            max_step_m: 0.6,
            max_integral_m: 0.15,
        }
    }
}

/// The controller's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pid {
    config: PidConfig,
    integral: [f64; 2],
    last_error: Option<[f64; 2]>,
}

impl Pid {
    /// At rest.
    pub fn new(config: PidConfig) -> Self {
        Self {
            config,
            ..Self::default()
        }
    }

    /// Forgets the integral and the last error.
    pub fn reset(&mut self) {
        self.integral = [0.0; 2];
        self.last_error = None;
    }

    /// Δx, Δy for error `e` (m) after `dt_s`.
    pub fn step(&mut self, e: [f64; 2], dt_s: f64) -> [f64; 2] {
        let c = self.config;
        let d = match self.last_error {
            Some(l) if dt_s > 0.0 => [(e[0] - l[0]) / dt_s, (e[1] - l[1]) / dt_s],
            _ => [0.0; 2],
        };
        self.last_error = Some(e);
        let raw = |i: [f64; 2]| -> [f64; 2] {
            core::array::from_fn(|k| c.kp * e[k] + i[k] + c.kd * d[k])
        };
        let candidate: [f64; 2] = core::array::from_fn(|k| {
            (self.integral[k] + c.ki * e[k] * dt_s).clamp(-c.max_integral_m, c.max_integral_m)
        });
        let out = raw(candidate);
        let n = out[0].hypot(out[1]);
        if n > c.max_step_m {
            // Saturated: keep the integral as it was (conditional integration).
            let o = raw(self.integral);
            let m = o[0].hypot(o[1]).max(1e-12);
            let s = (c.max_step_m / m).min(1.0);
            return [o[0] * s, o[1] * s];
        }
        self.integral = candidate;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturates_and_does_not_wind_up() {
        let mut p = Pid::new(PidConfig::default());
        for _ in 0..500 {
            let d = p.step([5.0, 0.0], 0.02);
            assert!(d[0].hypot(d[1]) <= 0.6 + 1e-12);
        }
        assert_eq!(p.integral, [0.0; 2], "no integration while saturated");
        // A small error integrates towards removing a steady offset.
        p.reset();
        let mut last = 0.0;
        for _ in 0..50 {
            last = p.step([0.05, 0.0], 0.02)[0];
        }
        assert!(last > 0.9 * 0.05, "{last}");
        assert!(p.integral[0] > 0.0 && p.integral[0] <= 0.15);
    }

    #[test]
    fn the_output_keeps_its_direction_when_saturated() {
        let mut p = Pid::new(PidConfig::default());
        let d = p.step([3.0, 4.0], 0.02);
        assert!((d[0] / d[1] - 0.75).abs() < 1e-9);
    }
}
