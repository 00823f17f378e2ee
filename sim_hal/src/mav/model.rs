//! The quadrotor of the simulated autopilot: a point mass under a cascaded position controller,
//! wind gusts, and the autopilot's external-force estimate. World ENU, SI units.
//!
//! Our choices, in the range of PX4's multicopter defaults (MPC_*): position gain 1.0 1/s
//! (MPC_XY_P 0.95, MPC_Z_P 1), velocity gains 2.5 / 4 1/s horizontal / vertical with integrals
//! of 0.8 1/s² horizontal (MPC_XY_VEL_I_ACC 0.4, raised so a steady wind is trimmed within
//! seconds) and 2 1/s² vertical (MPC_Z_VEL_I_ACC 2: a gripped object's weight), speed
//! limits 5 m/s horizontal, 2 m/s up, 1 m/s down (MPC_XY_VEL_MAX 12, MPC_Z_VEL_MAX_UP 3 and
//! _DN 1.5, lowered for picking), acceleration limits 5 m/s² horizontal (about 27° of tilt)
//! and 8 m/s² vertical (a thrust-to-weight ratio of 1.8: enough to hover with table III's
//! 870 g plate), a first-order thrust lag of 50 ms (motors and attitude loop).
//! The airframe: 1.5 kg, drag area CdA 0.05 m² (a 0.5 m quadrotor with its payload).

// Per-axis formulas over several arrays read clearer indexed than zipped.
#![allow(clippy::needless_range_loop)]

use crate::noise::Gaussian;

/// Gravity, m/s².
pub const G: f64 = 9.81;
const RHO: f64 = 1.225;

/// The airframe and its controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadParams {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Drag coefficient times area, m².
    pub cda_m2: f64,
    /// Position gain, 1/s.
    pub kp: f64,
    /// Velocity gains, 1/s: horizontal, vertical.
    pub kv_xy: f64,
    /// Vertical velocity gain, 1/s.
    pub kv_z: f64,
    /// Horizontal velocity integral gain, 1/s².
    pub ki: f64,
    /// Vertical velocity integral gain, 1/s².
    pub ki_z: f64,
    /// Speed limits, m/s: horizontal, up, down.
    pub v_max_xy: f64,
    /// Climb limit, m/s.
    pub v_max_up: f64,
    /// Descent limit, m/s.
    pub v_max_down: f64,
    /// Acceleration limits, m/s²: horizontal, vertical.
    pub a_max_xy: f64,
    /// Vertical acceleration limit, m/s².
    pub a_max_z: f64,
    /// Thrust lag, s.
    pub thrust_tau_s: f64,
    /// External-force estimate's low-pass time constant, s.
    pub force_tau_s: f64,
    /// Yaw rate limit, rad/s.
    pub yaw_rate_max: f64,
}

impl Default for QuadParams {
    fn default() -> Self {
        Self {
            mass_kg: 1.5,
            cda_m2: 0.05,
            kp: 1.0,
            kv_xy: 2.5,
            kv_z: 4.0,
            ki: 0.8,
            ki_z: 2.0,
            v_max_xy: 5.0,
            v_max_up: 2.0,
            v_max_down: 1.0,
            a_max_xy: 5.0,
            a_max_z: 8.0,
            thrust_tau_s: 0.05,
            force_tau_s: 0.1,
            yaw_rate_max: 1.5,
        }
    }
}

/// Wind: a mean and gusts, each axis a seeded Ornstein-Uhlenbeck process (a first-order
/// Dryden-like spectrum).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindParams {
    /// Mean wind, m/s ENU.
    pub mean_mps: [f64; 3],
    /// Gusts' standard deviation, m/s (horizontal; vertical is half).
    pub gust_std_mps: f64,
    /// Gusts' correlation time, s.
    pub gust_tau_s: f64,
    /// The seed.
    pub seed: u64,
}

impl Default for WindParams {
    fn default() -> Self {
        Self {
            mean_mps: [0.0; 3],
            gust_std_mps: 0.0,
            gust_tau_s: 2.0,
            seed: 1,
        }
    }
}

/// What the position controller tracks.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Target {
    /// Position, m.
    pub position_m: [f64; 3],
    /// Velocity feed-forward, m/s.
    pub velocity_mps: [f64; 3],
    /// Yaw, rad ENU.
    pub yaw_rad: f64,
    /// Descend at this speed instead of tracking z (landing), m/s.
    pub descend_mps: Option<f64>,
}

/// The quadrotor's state.
pub struct Quad {
    /// Parameters.
    pub params: QuadParams,
    /// Position, m.
    pub p: [f64; 3],
    /// Velocity, m/s.
    pub v: [f64; 3],
    /// Yaw, rad.
    pub yaw: f64,
    /// The thrust's acceleration (gravity removed), m/s², after the lag.
    pub a_thrust: [f64; 3],
    /// The controller's integral, m/s².
    integral: [f64; 3],
    /// The true external force (wind drag and any load), N.
    pub f_ext: [f64; 3],
    /// A load's force added by the caller (a gripped object's weight), N.
    pub f_load: [f64; 3],
    /// The autopilot's estimate of the external force, N.
    pub f_est: [f64; 3],
    /// Wind now, m/s.
    pub wind: [f64; 3],
    wind_params: WindParams,
    gust: [f64; 3],
    noise: Gaussian,
}

fn clamp_norm2(x: f64, y: f64, max: f64) -> (f64, f64) {
    let n = x.hypot(y);
    if n > max && n > 0.0 {
        (x * max / n, y * max / n)
    } else {
        (x, y)
    }
}

impl Quad {
    /// On the ground at `p`, motors off.
    pub fn new(params: QuadParams, wind: WindParams, p: [f64; 3]) -> Self {
        Self {
            params,
            p,
            v: [0.0; 3],
            yaw: 0.0,
            // On the ground with the motors off: no thrust.
            a_thrust: [0.0, 0.0, -G],
            integral: [0.0; 3],
            f_ext: [0.0; 3],
            f_load: [0.0; 3],
            f_est: [0.0; 3],
            wind: wind.mean_mps,
            wind_params: wind,
            gust: [0.0; 3],
            noise: Gaussian::new(wind.seed),
        }
    }

    /// On the ground (not climbing).
    pub fn on_ground(&self) -> bool {
        self.p[2] <= 0.02 && self.v[2].abs() < 0.2
    }

    /// The attitude (w, x, y, z), body FLU to ENU: tilted along the thrust, at the yaw.
    pub fn attitude(&self) -> [f64; 4] {
        let t = [self.a_thrust[0], self.a_thrust[1], self.a_thrust[2] + G];
        // Thrust along body z: roll and pitch from the thrust direction in the yawed frame.
        let (s, c) = self.yaw.sin_cos();
        let fwd = c * t[0] + s * t[1];
        let left = -s * t[0] + c * t[1];
        let pitch = fwd.atan2(t[2].max(0.1));
        let roll = (-left).atan2((t[2] * t[2] + fwd * fwd).sqrt().max(0.1));
        let (sr, cr) = (roll * 0.5).sin_cos();
        let (sp, cp) = (pitch * 0.5).sin_cos();
        let (sy, cy) = (self.yaw * 0.5).sin_cos();
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    }

    fn step_wind(&mut self, dt: f64) {
        let w = &self.wind_params;
        if w.gust_std_mps > 0.0 {
            let a = (-dt / w.gust_tau_s).exp();
            let b = (1.0 - a * a).sqrt();
            for (i, g) in self.gust.iter_mut().enumerate() {
                let std = if i == 2 { 0.5 } else { 1.0 } * w.gust_std_mps;
                *g = a * *g + b * std * self.noise.sample();
            }
        }
        for i in 0..3 {
            self.wind[i] = w.mean_mps[i] + self.gust[i];
        }
    }

    /// Advances `dt` seconds; `target` is `None` with the motors off.
    pub fn step(&mut self, dt: f64, target: Option<&Target>) {
        let q = self.params;
        self.step_wind(dt);
        let airborne = !self.on_ground() || target.is_some_and(|t| t.position_m[2] > self.p[2]);
        let a_cmd = match target {
            Some(t) if airborne || t.descend_mps.is_none() => self.control(dt, t),
            _ => {
                // Motors off (or idling down onto the ground): no thrust at all, so nothing
                // but gravity and the ground acts vertically (an earlier version held hover
                // thrust here, and a vertical gust lifted the disarmed vehicle off the ground).
                self.integral = [0.0; 3];
                [0.0, 0.0, -G]
            }
        };
        // Thrust lag.
        let k = dt / (q.thrust_tau_s + dt);
        for i in 0..3 {
            self.a_thrust[i] += k * (a_cmd[i] - self.a_thrust[i]);
        }
        // Drag of the air relative to the vehicle.
        let rel = [
            self.wind[0] - self.v[0],
            self.wind[1] - self.v[1],
            self.wind[2] - self.v[2],
        ];
        let speed = (rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]).sqrt();
        for i in 0..3 {
            self.f_ext[i] = 0.5 * RHO * q.cda_m2 * speed * rel[i] + self.f_load[i];
        }
        let v_prev = self.v;
        let p_prev = self.p;
        for i in 0..3 {
            let a = self.a_thrust[i] + self.f_ext[i] / q.mass_kg;
            self.v[i] += a * dt;
            self.p[i] += self.v[i] * dt;
        }
        if self.p[2] <= 0.0 {
            // The ground holds it: no sinking, no sliding.
            self.p[2] = 0.0;
            if self.v[2] < 0.0 || self.a_thrust[2] + self.f_ext[2] / q.mass_kg <= 0.0 {
                self.v = [0.0; 3];
                self.p[0] = p_prev[0];
                self.p[1] = p_prev[1];
            }
        }
        // The estimate: what the vehicle did minus what its thrust asked for, low-passed
        // (the accelerometer-and-thrust disturbance observer of the picking paper's eq. 5).
        let kf = dt / (q.force_tau_s + dt);
        for i in 0..3 {
            let a_meas = (self.v[i] - v_prev[i]) / dt;
            let f = q.mass_kg * (a_meas - self.a_thrust[i]);
            self.f_est[i] += kf * (f - self.f_est[i]);
        }
        if let Some(t) = target {
            let err = wrap(t.yaw_rad - self.yaw);
            self.yaw = wrap(self.yaw + err.clamp(-q.yaw_rate_max * dt, q.yaw_rate_max * dt));
        }
    }

    fn control(&mut self, dt: f64, t: &Target) -> [f64; 3] {
        let q = self.params;
        let mut v_cmd = [0.0; 3];
        for i in 0..3 {
            v_cmd[i] = q.kp * (t.position_m[i] - self.p[i]) + t.velocity_mps[i];
        }
        if let Some(d) = t.descend_mps {
            v_cmd[2] = -d;
        }
        let (vx, vy) = clamp_norm2(v_cmd[0], v_cmd[1], q.v_max_xy);
        v_cmd[0] = vx;
        v_cmd[1] = vy;
        v_cmd[2] = v_cmd[2].clamp(-q.v_max_down, q.v_max_up);
        let mut a = [0.0; 3];
        for i in 0..3 {
            let e = v_cmd[i] - self.v[i];
            let kv = if i == 2 { q.kv_z } else { q.kv_xy };
            let lim = if i == 2 { q.a_max_z } else { q.a_max_xy };
            // Anti-windup: the integral stays within the acceleration limit.
            let ki = if i == 2 { q.ki_z } else { q.ki };
            self.integral[i] = (self.integral[i] + ki * e * dt).clamp(-lim, lim);
            a[i] = kv * e + self.integral[i];
        }
        let (ax, ay) = clamp_norm2(a[0], a[1], q.a_max_xy);
        [ax, ay, a[2].clamp(-q.a_max_z, q.a_max_z)]
    }
}

fn wrap(a: f64) -> f64 {
    use std::f64::consts::PI;
    (a + PI).rem_euclid(2.0 * PI) - PI
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fly(q: &mut Quad, t: &Target, secs: f64) {
        let dt = 0.004;
        for _ in 0..(secs / dt) as usize {
            q.step(dt, Some(t));
        }
    }

    #[test]
    fn reaches_a_setpoint_within_limits_and_settles() {
        let mut q = Quad::new(QuadParams::default(), WindParams::default(), [0.0; 3]);
        let t = Target {
            position_m: [3.0, -2.0, 2.0],
            yaw_rad: 1.0,
            ..Target::default()
        };
        let mut vmax: f64 = 0.0;
        for _ in 0..2000 {
            q.step(0.004, Some(&t));
            vmax = vmax.max(q.v[0].hypot(q.v[1]));
        }
        let e: f64 = (0..3)
            .map(|i| (q.p[i] - t.position_m[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(e < 0.05, "error {e} at {:?}", q.p);
        assert!(vmax <= 5.0 + 1e-6, "{vmax}");
        assert!((q.yaw - 1.0).abs() < 1e-3);
    }

    #[test]
    fn a_steady_wind_is_estimated_and_trimmed_out() {
        let wind = WindParams {
            mean_mps: [8.0, 0.0, 0.0],
            ..WindParams::default()
        };
        let mut q = Quad::new(QuadParams::default(), wind, [0.0, 0.0, 2.0]);
        let t = Target {
            position_m: [0.0, 0.0, 2.0],
            ..Target::default()
        };
        fly(&mut q, &t, 15.0);
        let drag = 0.5 * RHO * 0.05 * 64.0;
        assert!((q.f_est[0] - drag).abs() < 0.1, "{:?} vs {drag}", q.f_est);
        assert!(q.p[0].abs() < 0.05, "drifted to {:?}", q.p);
    }

    #[test]
    fn gusts_are_seeded() {
        let wind = WindParams {
            gust_std_mps: 3.0,
            seed: 9,
            ..WindParams::default()
        };
        let t = Target {
            position_m: [0.0, 0.0, 2.0],
            ..Target::default()
        };
        let run = |seed| {
            let mut q = Quad::new(QuadParams::default(), WindParams { seed, ..wind }, [0.0; 3]);
            fly(&mut q, &t, 3.0);
            q.p
        };
        assert_eq!(run(9), run(9));
        assert_ne!(run(9), run(10));
    }
}
