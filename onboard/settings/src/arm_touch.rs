//! The `arm_touch` mission (`[arm_touch]`): the arm approaches a surface and holds a normal
//! force (annex D §V-A, annex E §III-D). What the controller is told (the target, the approach,
//! the force, its gains and priors) is apart from what only the simulator knows (the surface's
//! true pose and stiffness, the sensor's noise and drift), which the evaluation randomises.

use serde::{Deserialize, Serialize};

use crate::{Validator, non_negative, positive, within};

/// `[arm_touch]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmTouchMission {
    /// The point to touch, arm base frame, m.
    pub target: [f64; 3],
    /// Approach vector, base frame (into the surface).
    pub approach: [f64; 3],
    /// Set normal force, N.
    pub force_n: f64,
    /// Normal force that means contact, N.
    pub contact_n: f64,
    /// The free motion ends this far before the target along the approach, m.
    pub standoff_m: f64,
    /// Approach speed, m/s.
    pub approach_speed_mps: f64,
    /// No contact this far beyond the target: the approach gives up and holds, m (default: the
    /// standoff).
    #[serde(default)]
    pub overtravel_m: Option<f64>,
    /// How long the force is held after contact before the mission ends, s.
    pub hold_s: f64,
    /// The force controller.
    pub control: TouchControl,
    /// The simulated surface and sensor.
    pub sim: TouchSim,
    /// The randomised evaluation.
    #[serde(default)]
    pub evaluation: Option<TouchEvaluation>,
    /// Scripted faults.
    #[serde(default)]
    pub faults: TouchFaults,
    /// The targets the figures are scored against.
    pub targets: TouchTargets,
}

/// The controller's gains and priors (never the simulator's truth).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TouchControl {
    /// Closed-loop time constant of the force, s.
    pub time_constant_s: f64,
    /// Stiffness the online estimate starts from, N/m.
    pub stiffness_prior_npm: f64,
    /// Lowest stiffness the estimate may take, N/m.
    pub stiffness_min_npm: f64,
    /// Highest stiffness the estimate may take, N/m.
    pub stiffness_max_npm: f64,
    /// Largest set-point speed in contact, m/s.
    pub max_force_speed_mps: f64,
    /// Back-off in the safe state beyond the force's share, m.
    pub retract_m: f64,
}

/// The simulated surface (a plane) and sensor, for a single run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TouchSim {
    /// True stiffness, N/m.
    pub stiffness_npm: f64,
    /// Tilt of the surface normal from −approach, rad.
    pub tilt_rad: f64,
    /// Direction of the tilt about the approach, rad.
    pub tilt_azimuth_rad: f64,
    /// The surface lies this far beyond the target along the approach, m (negative: before it).
    pub offset_m: f64,
    /// Sensor noise, N (standard deviation per sample and axis).
    pub sensor_noise_n: f64,
    /// Sensor drift, N/√s (random walk per axis).
    pub sensor_drift_n: f64,
    /// Sensitivity error of the true sensor against its calibration sheet (fraction).
    pub sensitivity_error: f64,
    /// The true arm's DH lengths differ from the robot file's by up to this, m (seeded).
    #[serde(default)]
    pub dh_length_error_m: f64,
    /// The true arm's DH angles differ from the robot file's by up to this, rad (seeded).
    #[serde(default)]
    pub dh_angle_error_rad: f64,
}

/// The randomised evaluation: `runs` runs, seeds `seed`, `seed + 1`, ...; each run draws the
/// surface from its seed: stiffness log-uniform in the range, tilt and offset uniform.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TouchEvaluation {
    /// Runs.
    pub runs: u32,
    /// Stiffness range, N/m.
    pub stiffness_min_npm: f64,
    /// Stiffness range, N/m.
    pub stiffness_max_npm: f64,
    /// Largest tilt, rad.
    pub tilt_max_rad: f64,
    /// Largest offset either way, m.
    pub offset_max_m: f64,
}

/// A time window of a fault, s of mission time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultWindow {
    /// From, s.
    pub from_s: f64,
    /// Until, s.
    pub until_s: f64,
}

/// Scripted faults of the arm and the sensor.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TouchFaults {
    /// Joint (0-5) whose firmware freezes (heartbeat loss) in `joint_silent`.
    #[serde(default)]
    pub silent_joint: usize,
    /// When that joint is silent.
    #[serde(default)]
    pub joint_silent: Option<FaultWindow>,
    /// When the sensor sends nothing.
    #[serde(default)]
    pub sensor_silent: Option<FaultWindow>,
    /// When frames on the arm's bus are destroyed with `corrupt_probability`.
    #[serde(default)]
    pub corrupt: Option<FaultWindow>,
    /// Probability a frame is destroyed in `corrupt`.
    #[serde(default)]
    pub corrupt_probability: f64,
}

/// The targets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TouchTargets {
    /// |F − F_set| bound, N.
    pub force_error_n: f64,
    /// Within this long of contact, s.
    pub settle_s: f64,
    /// Orthogonal position error bound, m.
    pub position_error_m: f64,
}

impl ArmTouchMission {
    /// Checks every value; keys under `arm_touch.`.
    pub(crate) fn validate(&self, v: &mut Validator) {
        let n = self.approach.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(n.is_finite() && n > 1e-9) {
            v.check(
                "arm_touch.approach",
                Err("must be a non-zero vector".into()),
            );
        }
        for (k, x) in self.target.iter().enumerate() {
            if !x.is_finite() {
                v.check(
                    format!("arm_touch.target[{k}]"),
                    Err("must be finite".into()),
                );
            }
        }
        v.check("arm_touch.force_n", positive(self.force_n));
        v.check("arm_touch.contact_n", positive(self.contact_n));
        if self.contact_n >= self.force_n {
            v.check("arm_touch.contact_n", Err("must be below force_n".into()));
        }
        v.check("arm_touch.standoff_m", within(self.standoff_m, 0.001, 0.5));
        v.check(
            "arm_touch.approach_speed_mps",
            within(self.approach_speed_mps, 1e-4, 0.5),
        );
        if let Some(o) = self.overtravel_m {
            v.check("arm_touch.overtravel_m", within(o, 0.001, 0.5));
        }
        v.check("arm_touch.hold_s", positive(self.hold_s));
        let c = &self.control;
        v.check(
            "arm_touch.control.time_constant_s",
            within(c.time_constant_s, 1e-3, 10.0),
        );
        v.check(
            "arm_touch.control.stiffness_prior_npm",
            positive(c.stiffness_prior_npm),
        );
        v.check(
            "arm_touch.control.stiffness_min_npm",
            positive(c.stiffness_min_npm),
        );
        if !(c.stiffness_min_npm..=c.stiffness_max_npm).contains(&c.stiffness_prior_npm) {
            v.check(
                "arm_touch.control.stiffness_prior_npm",
                Err("must lie between stiffness_min_npm and stiffness_max_npm".into()),
            );
        }
        v.check(
            "arm_touch.control.max_force_speed_mps",
            positive(c.max_force_speed_mps),
        );
        v.check("arm_touch.control.retract_m", non_negative(c.retract_m));
        let s = &self.sim;
        v.check("arm_touch.sim.stiffness_npm", positive(s.stiffness_npm));
        v.check("arm_touch.sim.tilt_rad", within(s.tilt_rad, 0.0, 1.0));
        v.check(
            "arm_touch.sim.tilt_azimuth_rad",
            within(s.tilt_azimuth_rad, -7.0, 7.0),
        );
        v.check(
            "arm_touch.sim.offset_m",
            within(s.offset_m, -0.9 * self.standoff_m, 0.05),
        );
        v.check(
            "arm_touch.sim.sensor_noise_n",
            non_negative(s.sensor_noise_n),
        );
        v.check(
            "arm_touch.sim.sensor_drift_n",
            non_negative(s.sensor_drift_n),
        );
        v.check(
            "arm_touch.sim.sensitivity_error",
            within(s.sensitivity_error, -0.5, 0.5),
        );
        v.check(
            "arm_touch.sim.dh_length_error_m",
            within(s.dh_length_error_m, 0.0, 0.01),
        );
        v.check(
            "arm_touch.sim.dh_angle_error_rad",
            within(s.dh_angle_error_rad, 0.0, 0.05),
        );
        if let Some(e) = &self.evaluation {
            v.check(
                "arm_touch.evaluation.runs",
                within(f64::from(e.runs), 1.0, 10_000.0),
            );
            v.check(
                "arm_touch.evaluation.stiffness_min_npm",
                positive(e.stiffness_min_npm),
            );
            if e.stiffness_max_npm < e.stiffness_min_npm {
                v.check(
                    "arm_touch.evaluation.stiffness_max_npm",
                    Err("must not be below stiffness_min_npm".into()),
                );
            }
            v.check(
                "arm_touch.evaluation.tilt_max_rad",
                within(e.tilt_max_rad, 0.0, 1.0),
            );
            v.check(
                "arm_touch.evaluation.offset_max_m",
                within(e.offset_max_m, 0.0, 0.9 * self.standoff_m),
            );
        }
        let f = &self.faults;
        v.check(
            "arm_touch.faults.silent_joint",
            within(f.silent_joint as f64, 0.0, 5.0),
        );
        for (k, w) in [
            ("joint_silent", f.joint_silent),
            ("sensor_silent", f.sensor_silent),
            ("corrupt", f.corrupt),
        ] {
            if let Some(w) = w {
                v.check(
                    format!("arm_touch.faults.{k}.from_s"),
                    non_negative(w.from_s),
                );
                if w.until_s <= w.from_s {
                    v.check(
                        format!("arm_touch.faults.{k}.until_s"),
                        Err("must be after from_s".into()),
                    );
                }
            }
        }
        v.check(
            "arm_touch.faults.corrupt_probability",
            within(f.corrupt_probability, 0.0, 1.0),
        );
        let t = &self.targets;
        v.check("arm_touch.targets.force_error_n", positive(t.force_error_n));
        v.check("arm_touch.targets.settle_s", positive(t.settle_s));
        v.check(
            "arm_touch.targets.position_error_m",
            positive(t.position_error_m),
        );
    }
}
