//! Robot and mission configuration: the TOML schema, loading, and validation.
//!
//! Unknown keys, wrong types and out-of-range values are errors that name the file, the key and
//! the reason in one line ([`ConfigError`]); nothing here panics on bad input.

pub mod arm_touch;
pub mod canopen;
pub mod doa_matrix;
mod error;
pub mod formation;
pub mod graph;
mod load;
pub mod mav_devices;
pub mod mav_pick;
pub mod mavlink;
pub mod mission;
pub mod radio;
pub mod rcamp;
pub mod registration;
pub mod robot;
pub mod tactile;
pub mod teleop;
pub mod wifi_devices;
pub mod world;
pub mod xview;

pub use error::ConfigError;
pub use load::{load_mission, load_robot, parse_toml, robot_path, table_into};
pub use mission::MissionConfig;
pub use robot::RobotConfig;
pub use world::WorldSpec;

/// A check of one value: `Err(reason)` when it is out of range.
pub(crate) type Check = Result<(), String>;

/// Collects the first range error with the key it belongs to.
pub(crate) struct Validator {
    first: Option<(String, String)>,
}

impl Validator {
    pub(crate) fn new() -> Self {
        Self { first: None }
    }

    /// Records `check` against `key` unless an earlier check already failed.
    pub(crate) fn check(&mut self, key: impl Into<String>, check: Check) {
        if self.first.is_none()
            && let Err(reason) = check
        {
            self.first = Some((key.into(), reason));
        }
    }

    pub(crate) fn finish(self) -> Result<(), (String, String)> {
        match self.first {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

/// `v` must be finite and > 0.
pub(crate) fn positive(v: f64) -> Check {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(format!("must be a finite number > 0, got {}", num(v)))
    }
}

/// `v` must be finite and >= 0.
pub(crate) fn non_negative(v: f64) -> Check {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(format!("must be a finite number >= 0, got {}", num(v)))
    }
}

/// `v` must be finite.
pub(crate) fn finite(v: f64) -> Check {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("must be a finite number, got {}", num(v)))
    }
}

/// `v` must lie in `[lo, hi]`.
pub(crate) fn within(v: f64, lo: f64, hi: f64) -> Check {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(format!("must be between {lo} and {hi}, got {}", num(v)))
    }
}

/// A number for an error message: very large or very small values in exponent form, so that
/// `1e300` is not printed as three hundred digits.
pub fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e7).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}
