//! The motor and gear behind a simulated drive: a first-order velocity loop (the drive's inner
//! current and speed controllers lumped into one time constant) acting through a torque limit
//! on a rigid inertia with viscous friction and an external load, then a gear.
//!
//! Motor side: J ω̇ = τ − b ω − τ_load, with τ the torque the loop asks for, J (ω* − ω)/T + b ω +
//! τ_load, saturated at ±τ_max (the current limit times the torque constant). Output side:
//! θ_out = θ_motor / N. Integrated with explicit Euler at a fixed 100 µs step, so a run is the
//! same whatever the caller's step.

use hal::Nanos;

/// The integration step (our choice: 10× finer than the fastest 1 kHz SYNC, and far below the
/// 5 ms velocity time constant, so Euler stays accurate and stable).
pub const STEP_NS: Nanos = 100_000;

/// Motor and gear parameters (motor side unless named otherwise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorParams {
    /// Closed-loop velocity time constant, s.
    pub velocity_time_constant_s: f64,
    /// Rotor plus reflected load inertia, kg·m².
    pub inertia_kgm2: f64,
    /// Viscous friction, N·m·s/rad.
    pub viscous_nms: f64,
    /// Rated torque (0x6076), N·m: the unit of the torque actual value.
    pub rated_torque_nm: f64,
    /// Torque at the current limit (0x6073 × torque constant), N·m.
    pub torque_limit_nm: f64,
    /// How long the current may stay at its limit before the drive trips with EMCY 0x2310
    /// (an i²t guard reduced to a timer), ns.
    pub overcurrent_trip_ns: Nanos,
    /// Gear ratio N (motor revolutions per output revolution).
    pub gear_ratio: f64,
}

impl Default for MotorParams {
    /// A 200 W-class brushless servo with a 50:1 gear, as in tracked UGV drives and arm joints
    /// (our numbers, of the order of their data sheets): 5 ms loop, 1e-4 kg·m², 0.32 N·m rated,
    /// 0.96 N·m peak (3× rated), trips after 300 ms at the limit.
    fn default() -> Self {
        Self {
            velocity_time_constant_s: 0.005,
            inertia_kgm2: 1e-4,
            viscous_nms: 1e-4,
            rated_torque_nm: 0.32,
            torque_limit_nm: 0.96,
            overcurrent_trip_ns: 300_000_000,
            gear_ratio: 50.0,
        }
    }
}

/// The motor's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motor {
    /// Motor angle, rad.
    pub theta_rad: f64,
    /// Motor velocity, rad/s.
    pub omega_radps: f64,
    /// Torque of the last step, N·m.
    pub torque_nm: f64,
    /// The torque limit saturated in the last step.
    pub saturated: bool,
    /// Time spent at the limit without a break, ns.
    pub saturated_ns: Nanos,
}

impl Motor {
    /// One integration step of `dt_ns`; `omega_cmd` is the loop's set point (`None`: power
    /// stage off, the motor coasts); `load_nm` resists the motion like friction (a blocked
    /// track): it can hold the motor still but never turns it backwards.
    pub fn step(&mut self, p: &MotorParams, omega_cmd: Option<f64>, load_nm: f64, dt_ns: Nanos) {
        let dt = dt_ns as f64 * 1e-9;
        let w = self.omega_radps;
        let l = load_nm.abs();
        let (torque, saturated) = match omega_cmd {
            Some(cmd) => {
                let push = if w != 0.0 {
                    w.signum()
                } else {
                    (cmd - w).signum()
                };
                let want = p.inertia_kgm2 * (cmd - w) / p.velocity_time_constant_s
                    + p.viscous_nms * w
                    + l * push;
                (
                    want.clamp(-p.torque_limit_nm, p.torque_limit_nm),
                    want.abs() > p.torque_limit_nm,
                )
            }
            None => (0.0, false),
        };
        let drive = torque - p.viscous_nms * w;
        let new_w = if w == 0.0 {
            // At rest the load holds up to its size (static friction).
            if drive.abs() <= l {
                0.0
            } else {
                (drive - l * drive.signum()) / p.inertia_kgm2 * dt
            }
        } else {
            let v = w + (drive - l * w.signum()) / p.inertia_kgm2 * dt;
            // Crossing zero against the drive torque: friction and load stop the motor there.
            if v.signum() != w.signum() && drive.abs() <= l + p.viscous_nms * w.abs() {
                0.0
            } else {
                v
            }
        };
        self.omega_radps = new_w;
        self.theta_rad += new_w * dt;
        self.torque_nm = torque;
        self.saturated = saturated;
        self.saturated_ns = if saturated {
            self.saturated_ns + dt_ns
        } else {
            0
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_response_limit_and_coasting() {
        let p = MotorParams::default();
        let mut m = Motor::default();
        // 10 rad/s is far below the torque limit: after one time constant about 63 %.
        for _ in 0..50 {
            m.step(&p, Some(10.0), 0.0, STEP_NS);
        }
        assert!((m.omega_radps - 6.3).abs() < 0.3, "{}", m.omega_radps);
        // A step to 1000 rad/s saturates.
        m.step(&p, Some(1000.0), 0.0, STEP_NS);
        assert!(m.saturated && (m.torque_nm - p.torque_limit_nm).abs() < 1e-12);
        // A load above the limit stalls the motor and keeps it saturated.
        let mut s = Motor::default();
        for _ in 0..1000 {
            s.step(&p, Some(10.0), 2.0, STEP_NS);
        }
        assert!(s.saturated && s.saturated_ns == 100_000_000 && s.omega_radps.abs() < 1e-6);
        // Power off: the motor coasts to a stop and stays there.
        for _ in 0..100_000 {
            m.step(&p, None, 0.05, STEP_NS);
        }
        assert_eq!(m.omega_radps, 0.0);
    }
}
