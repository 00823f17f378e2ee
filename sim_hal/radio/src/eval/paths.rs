//! Teleoperation-style drives past an AP: legs between random waypoints, turns, pauses.
//!
//! The operator of annex C §3.4 drove short missions along different paths; here a seeded
//! generator stands in: waypoints in an annulus around the AP, a unicycle that turns on the spot
//! when far off its heading and steers in an arc otherwise, a speed drawn per leg, and a pause at
//! some waypoints. All ranges are our choice, set to what a cautious operator of a small UGV does.

use std::f64::consts::{PI, TAU};

use rand_chacha::ChaCha8Rng;

use crate::rng::uniform;

/// Ranges of the generated drives.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriveConfig {
    /// Waypoints lie this far from the AP at least, m.
    pub min_radius_m: f64,
    /// ... and at most, m.
    pub max_radius_m: f64,
    /// Slowest leg speed, m/s.
    pub min_speed_mps: f64,
    /// Fastest leg speed, m/s.
    pub max_speed_mps: f64,
    /// Largest yaw rate, rad/s.
    pub max_yaw_rate_radps: f64,
    /// Heading error beyond which the robot turns on the spot, rad.
    pub turn_in_place_rad: f64,
    /// Chance of pausing at a waypoint.
    pub pause_probability: f64,
    /// Longest pause, s.
    pub max_pause_s: f64,
}

impl Default for DriveConfig {
    fn default() -> Self {
        Self {
            min_radius_m: 2.0,
            max_radius_m: 16.0,
            min_speed_mps: 0.15,
            max_speed_mps: 0.45,
            max_yaw_rate_radps: 0.5,
            turn_in_place_rad: 0.6,
            pause_probability: 0.3,
            max_pause_s: 5.0,
        }
    }
}

/// The robot's true motion in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Pose (x, y, yaw), world frame.
    pub pose: [f64; 3],
    /// Forward speed, m/s.
    pub linear_mps: f64,
    /// Yaw rate, rad/s.
    pub angular_radps: f64,
}

/// A seeded operator driving between random waypoints around `centre`.
#[derive(Debug, Clone)]
pub struct Driver {
    cfg: DriveConfig,
    centre: [f64; 2],
    rng: ChaCha8Rng,
    pose: [f64; 3],
    goal: [f64; 2],
    speed: f64,
    pause_s: f64,
}

impl Driver {
    /// Starts at a random waypoint, facing a random way.
    pub fn new(cfg: &DriveConfig, centre: [f64; 2], mut rng: ChaCha8Rng) -> Self {
        let start = waypoint(cfg, centre, &mut rng);
        let yaw = TAU * uniform(&mut rng) - PI;
        let mut d = Self {
            cfg: cfg.clone(),
            centre,
            rng,
            pose: [start[0], start[1], yaw],
            goal: start,
            speed: cfg.min_speed_mps,
            pause_s: 0.0,
        };
        d.next_leg();
        d
    }

    fn next_leg(&mut self) {
        self.goal = waypoint(&self.cfg, self.centre, &mut self.rng);
        let c = &self.cfg;
        self.speed = c.min_speed_mps + (c.max_speed_mps - c.min_speed_mps) * uniform(&mut self.rng);
        if uniform(&mut self.rng) < c.pause_probability {
            self.pause_s = c.max_pause_s * uniform(&mut self.rng);
        }
    }

    /// Advances `dt` seconds and returns the motion over the step.
    pub fn step(&mut self, dt: f64) -> Motion {
        if self.pause_s > 0.0 {
            self.pause_s -= dt;
            return Motion {
                pose: self.pose,
                linear_mps: 0.0,
                angular_radps: 0.0,
            };
        }
        let [x, y, yaw] = self.pose;
        let (dx, dy) = (self.goal[0] - x, self.goal[1] - y);
        if dx.hypot(dy) < 0.3 {
            self.next_leg();
            return Motion {
                pose: self.pose,
                linear_mps: 0.0,
                angular_radps: 0.0,
            };
        }
        let err = hal::angle::wrap(dy.atan2(dx) - yaw);
        let w_max = self.cfg.max_yaw_rate_radps;
        let (v, w) = if err.abs() > self.cfg.turn_in_place_rad {
            (0.0, w_max * err.signum())
        } else {
            (self.speed, (1.5 * err).clamp(-w_max, w_max))
        };
        let mid = yaw + 0.5 * w * dt;
        self.pose = [
            x + v * dt * mid.cos(),
            y + v * dt * mid.sin(),
            hal::angle::wrap(yaw + w * dt),
        ];
        Motion {
            pose: self.pose,
            linear_mps: v,
            angular_radps: w,
        }
    }
}

fn waypoint(cfg: &DriveConfig, centre: [f64; 2], rng: &mut ChaCha8Rng) -> [f64; 2] {
    // Uniform over the annulus area.
    let (r0, r1) = (cfg.min_radius_m, cfg.max_radius_m);
    let r = (r0 * r0 + (r1 * r1 - r0 * r0) * uniform(rng)).sqrt();
    let a = TAU * uniform(rng);
    [centre[0] + r * a.cos(), centre[1] + r * a.sin()]
}
