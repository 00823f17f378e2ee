//! The `registration` mission (`[registration]`): annex F's evaluation of UAV–UGV map
//! registration. Each trial draws a site (outdoor or indoor), the UAV's reconstruction and the
//! UGV's run from its seed; the growing sub-map is registered against the UAV map in each
//! set-up (basic, intermediate, complex) by each realization (table I), at each sub-map size.

use serde::{Deserialize, Serialize};

use crate::{Validator, positive, within};

/// `[registration]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegistrationMission {
    /// `outdoor` (the Montelibretti-like site) or `indoor` (the Dortmund-like hall).
    pub site: String,
    /// Trials, seeds `seed`, `seed + 1`, ... (table II: 20).
    pub trials: u32,
    /// Realizations (table I's names: `fpfh`, `fpfh-gr`, `fpfh-fgr`, `shot`, ...).
    pub methods: Vec<String>,
    /// Set-ups: `basic`, `intermediate`, `complex`.
    pub setups: Vec<String>,
    /// The UGV's scanner (default: the simulator's 16-beam one).
    #[serde(default)]
    pub scanner: UgvScanner,
    /// Sub-map sizes to register, in scans, ascending.
    pub scans: Vec<u32>,
    /// A registration succeeds within this translation error, m (annex F: 3 m).
    #[serde(default = "three")]
    pub max_translation_m: f64,
    /// ... and this rotation error, degrees (annex F: 5°).
    #[serde(default = "five")]
    pub max_rotation_deg: f64,
    /// A sub-map size registers reliably when this fraction of trials succeed (annex F: 90 %).
    #[serde(default = "ninety")]
    pub reliable_fraction: f64,
    /// The basic and intermediate crops' margin around the sub-map, m (ours).
    #[serde(default = "margin")]
    pub crop_margin_m: f64,
    /// Go on registering the larger sub-maps after the first reliable size (the error curves of
    /// fig. 6); off, a realization stops there (table II needs only the first).
    #[serde(default)]
    pub all_sizes: bool,
}

/// The UGV's LiDAR in the simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UgvScanner {
    /// A 16-beam scanner, 30° of vertical field, 0.5° of azimuth, 40 m: sparse rings.
    #[default]
    Multibeam,
    /// The reference's platform: a rotating 2-D scanner (±50° at 1°, 1° of azimuth, 50 m),
    /// dense.
    #[serde(rename = "rotating_2d")]
    Rotating2d,
}

fn three() -> f64 {
    3.0
}
fn five() -> f64 {
    5.0
}
fn ninety() -> f64 {
    0.9
}
fn margin() -> f64 {
    5.0
}

/// The set-up names.
pub const SETUPS: &[&str] = &["basic", "intermediate", "complex"];

impl RegistrationMission {
    pub(crate) fn validate(&self, v: &mut Validator) {
        let k = |s: &str| format!("registration.{s}");
        v.check(
            k("site"),
            if matches!(self.site.as_str(), "outdoor" | "indoor") {
                Ok(())
            } else {
                Err(format!("{:?}: outdoor or indoor", self.site))
            },
        );
        v.check(
            k("trials"),
            if self.trials == 0 {
                Err("at least 1".into())
            } else {
                Ok(())
            },
        );
        v.check(
            k("methods"),
            if self.methods.is_empty() {
                Err("name at least one realization".into())
            } else {
                Ok(())
            },
        );
        for s in &self.setups {
            if !SETUPS.contains(&s.as_str()) {
                v.check(k("setups"), Err(format!("{s:?} is not one of {SETUPS:?}")));
            }
        }
        if self.setups.is_empty() {
            v.check(k("setups"), Err("name at least one set-up".into()));
        }
        v.check(
            k("scans"),
            if self.scans.is_empty()
                || self.scans.contains(&0)
                || self.scans.windows(2).any(|w| w[0] >= w[1])
            {
                Err("sizes of at least 1 scan, strictly ascending".into())
            } else {
                Ok(())
            },
        );
        v.check(k("max_translation_m"), positive(self.max_translation_m));
        v.check(
            k("max_rotation_deg"),
            within(self.max_rotation_deg, 0.0, 180.0),
        );
        v.check(
            k("reliable_fraction"),
            within(self.reliable_fraction, 0.0, 1.0),
        );
        v.check(k("crop_margin_m"), within(self.crop_margin_m, 0.0, 100.0));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
site = "outdoor"
trials = 2
methods = ["shot"]
setups = ["basic"]
scans = [1, 3]
"#;

    fn parse(extra: &str) -> Result<RegistrationMission, crate::ConfigError> {
        crate::parse_toml(std::path::Path::new("m.toml"), &format!("{BASE}{extra}"))
    }

    #[test]
    fn the_scanner_defaults_to_the_16_beam_one_and_names_the_rotating_one() {
        assert_eq!(parse("").expect("parses").scanner, UgvScanner::Multibeam);
        assert_eq!(
            parse("scanner = \"rotating_2d\"").expect("parses").scanner,
            UgvScanner::Rotating2d
        );
        let err = parse("scanner = \"velodyne\"").expect_err("unknown scanner");
        assert!(err.to_string().contains("velodyne"), "{err}");
    }

    #[test]
    fn sizes_must_ascend_and_setups_exist() {
        let first_error = |m: &RegistrationMission| {
            let mut v = crate::Validator::new();
            m.validate(&mut v);
            v.finish().err().map(|(key, _)| key)
        };
        let good = parse("").expect("parses");
        assert_eq!(first_error(&good), None);
        let mut m = good.clone();
        m.scans = vec![3, 3];
        assert_eq!(first_error(&m).as_deref(), Some("registration.scans"));
        let mut m = good;
        m.setups = vec!["hard".into()];
        assert_eq!(first_error(&m).as_deref(), Some("registration.setups"));
    }
}
