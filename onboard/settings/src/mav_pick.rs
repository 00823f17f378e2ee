//! The `mav_pick` mission (`[mav_pick]`): repeated trials of aerial picking and delivery (the
//! picking paper's table IV). Each trial draws its object, its placement, the MAV's start, the
//! wind and the platform's direction from its seed, within the ranges here (fixed before the
//! first run); the drop zone is the mission's first goal.

use serde::{Deserialize, Serialize};

use crate::{Validator, non_negative, positive, within};

/// `[mav_pick]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MavPickMission {
    /// Trials, seeds `seed`, `seed + 1`, ...
    pub trials: u32,
    /// A trial fails when nothing is delivered within this, s.
    pub trial_timeout_s: f64,
    /// Also run every trial without the tracker (the reference's frame-to-frame detection), on
    /// the same seeds, and report it beside.
    #[serde(default)]
    pub compare_without_tracking: bool,
    /// The object: shapes and colours drawn from.
    #[serde(default)]
    pub objects: PickObjects,
    /// Where the object lies: within this radius of the origin (or of the platform's centre),
    /// m.
    pub placement_radius_m: f64,
    /// The MAV starts on the ground within this of the object (it sees it from h), m.
    pub start_offset_m: f64,
    /// The wind.
    #[serde(default)]
    pub wind: PickWind,
    /// A moving platform the object lies on.
    #[serde(default)]
    pub platform: Option<PickPlatform>,
    /// The camera's pixel noise, 0-255 units (the renderer's σ).
    #[serde(default = "default_pixel_noise")]
    pub pixel_noise: f64,
    /// The camera mount's calibration error the controller does not know: up to this much
    /// tilt, rad, and this much offset, m.
    #[serde(default)]
    pub mount_error: MountError,
}

fn default_pixel_noise() -> f64 {
    4.0
}

/// What objects a trial draws from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PickObjects {
    /// `bent` (table III: 165 mm, 520 g, 30°; convex or concave at random) and `flat` (150 mm,
    /// 870 g).
    pub shapes: Vec<String>,
    /// `red`, `blue`, `black`.
    pub colours: Vec<String>,
}

impl Default for PickObjects {
    fn default() -> Self {
        Self {
            shapes: vec!["bent".into()],
            colours: vec!["red".into(), "blue".into(), "black".into()],
        }
    }
}

/// The wind of a trial: a mean of random direction and speed up to `mean_max_mps`, and gusts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PickWind {
    /// Largest mean speed, m/s.
    pub mean_max_mps: f64,
    /// Gusts' standard deviation, m/s.
    pub gust_std_mps: f64,
    /// Gusts' correlation time, s.
    #[serde(default = "default_gust_tau")]
    pub gust_tau_s: f64,
}

fn default_gust_tau() -> f64 {
    2.0
}

impl Default for PickWind {
    /// Still air.
    fn default() -> Self {
        Self {
            mean_max_mps: 0.0,
            gust_std_mps: 0.0,
            gust_tau_s: default_gust_tau(),
        }
    }
}

/// A platform moving in a straight line in a random direction (a cart, a UGV's top).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PickPlatform {
    /// Speed, m/s (the reference: 0.1 m/s, not told to the MAV).
    pub speed_mps: f64,
    /// Top size, m.
    pub size_m: [f64; 2],
    /// Top height, m (known to the controller, as the ground is).
    pub height_m: f64,
}

/// The mount calibration's error.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MountError {
    /// Largest tilt error, rad.
    pub tilt_rad: f64,
    /// Largest offset error, m.
    pub offset_m: f64,
}

impl MavPickMission {
    pub(crate) fn validate(&self, v: &mut Validator) {
        if self.trials == 0 || self.trials > 10_000 {
            v.check("mav_pick.trials", Err("must be 1 to 10000".into()));
        }
        v.check(
            "mav_pick.trial_timeout_s",
            within(self.trial_timeout_s, 5.0, 3600.0),
        );
        v.check(
            "mav_pick.placement_radius_m",
            non_negative(self.placement_radius_m),
        );
        v.check(
            "mav_pick.start_offset_m",
            within(self.start_offset_m, 0.0, 2.0),
        );
        v.check(
            "mav_pick.wind.mean_max_mps",
            within(self.wind.mean_max_mps, 0.0, 20.0),
        );
        v.check(
            "mav_pick.wind.gust_std_mps",
            within(self.wind.gust_std_mps, 0.0, 10.0),
        );
        v.check("mav_pick.wind.gust_tau_s", positive(self.wind.gust_tau_s));
        v.check("mav_pick.pixel_noise", within(self.pixel_noise, 0.0, 64.0));
        v.check(
            "mav_pick.mount_error.tilt_rad",
            within(self.mount_error.tilt_rad, 0.0, 0.2),
        );
        v.check(
            "mav_pick.mount_error.offset_m",
            within(self.mount_error.offset_m, 0.0, 0.1),
        );
        if self.objects.shapes.is_empty() {
            v.check("mav_pick.objects.shapes", Err("must not be empty".into()));
        }
        for (i, s) in self.objects.shapes.iter().enumerate() {
            if !matches!(s.as_str(), "bent" | "flat") {
                v.check(
                    format!("mav_pick.objects.shapes[{i}]"),
                    Err(format!("{s:?} is not bent or flat")),
                );
            }
        }
        if self.objects.colours.is_empty() {
            v.check("mav_pick.objects.colours", Err("must not be empty".into()));
        }
        for (i, c) in self.objects.colours.iter().enumerate() {
            if !matches!(c.as_str(), "red" | "blue" | "black") {
                v.check(
                    format!("mav_pick.objects.colours[{i}]"),
                    Err(format!("{c:?} is not red, blue or black")),
                );
            }
        }
        if let Some(p) = &self.platform {
            v.check("mav_pick.platform.speed_mps", within(p.speed_mps, 0.0, 2.0));
            v.check("mav_pick.platform.size_m[0]", positive(p.size_m[0]));
            v.check("mav_pick.platform.size_m[1]", positive(p.size_m[1]));
            v.check("mav_pick.platform.height_m", within(p.height_m, 0.05, 3.0));
        }
    }
}
