//! Configuration of the DoA task: adapters, filters, estimator choice and its tuning.

use core::fmt;

use hal::wifi::{AdapterPlacement, MAX_ADAPTERS};

use crate::calibration::CalibrationConfig;
use crate::geometry::{AdapterGeometry, ugv_default_adapters};
use crate::output::EstimatorKind;
use crate::path_loss::PathLossConfig;

/// Tuning of the world-frame fit ([`EstimatorKind::WorldFit`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct WorldFitConfig {
    /// Travel the fit looks back over at most, m (our choice: 2 m, past which the weights are < 4 %).
    pub window_m: f64,
    /// Samples weigh `exp(-travel since / decay_m)`. Our choice: 0.6 m, chosen on the
    /// evaluation of `sim_radio::eval`: the gradient of shadowing decorrelating over 3 m changes
    /// noticeably within a metre, while fading needs a few decimetres of samples to average.
    pub decay_m: f64,
    /// Samples older than this are dropped even when the robot has not moved, s (our choice:
    /// 60 s; the field is static, only the window's travel normally retires a sample).
    pub max_age_s: f64,
    /// Travel the window must span before the fit is trusted, m. Our choice: 0.3 m, a few
    /// fading decorrelation lengths, so the fit no longer rests on one static fading pattern.
    pub min_travel_m: f64,
    /// Near the AP the decay is at most this fraction of the distance the RSS level gives (the
    /// path-loss gradient turns within a fraction of the distance); 0 turns it off. Our choice: 0.15,
    /// chosen on the evaluation.
    pub near_field_decay_fraction: f64,
    /// Samples of one adapter closer than this (and turned less than `merge_rotation_rad`) are
    /// averaged into one, m. Our choice: lambda / 4, where fading is still strongly correlated.
    pub merge_spacing_m: f64,
    /// Rotation below which samples are merged, rad (our choice: 5 degrees).
    pub merge_rotation_rad: f64,
    /// Prior spread of the gradient across the arrival bearing, dB/m: shadowing bends the
    /// gradient off the bearing to the AP. Our choice: near sigma sqrt(2) / d_c = 0.94 dB/m for
    /// 2 dB shadowing decorrelating over 3 m, reduced to 0.7 dB/m on the evaluation.
    pub cross_gradient_std_db_per_m: f64,
    /// Whether the fit holds the gradient's magnitude along the bearing near the path-loss value
    /// `10 eta / (d ln 10)`, with `d` read from the RSS level (annex B eqs. 1 and 5).
    pub magnitude_prior: bool,
    /// Whether `eta` and the RSS at 1 m of that prior are learned online
    /// ([`crate::path_loss`]); until they are, the fit runs without the magnitude prior. Off, the
    /// two fixed values below are used.
    pub learn_path_loss: bool,
    /// Tuning of the online path-loss estimate.
    pub path_loss: PathLossConfig,
    /// Fixed path-loss exponent of the prior, used only with `learn_path_loss = false` (our
    /// choice: 2, free space; nothing of a particular site is assumed).
    pub prior_path_loss_exponent: f64,
    /// Fixed RSS at 1 m of the prior for a 0 dBi receiver, dBm, used only with
    /// `learn_path_loss = false` (our choice: -35 dBm, an AP between 15 and 30 dBm).
    pub prior_rss_1m_dbm: f64,
    /// Relative spread of the prior magnitude. Our choice: 0.3 (chosen on the evaluation; a wall or
    /// a 4 dB error in the RSS at 1 m moves the distance by that much).
    pub magnitude_rel_std: f64,
    /// Per-sample RSS spread assumed before the first fit has measured it, dB (our choice:
    /// 5.6 dB, Rayleigh fading in dB).
    pub initial_noise_std_db: f64,
    /// IRLS steps of the Gamma GLM against fading (our choice: 3; 0 keeps plain least squares in dB).
    pub glm_iterations: u8,
    /// Whether an adapter that heard nothing (`Failed(Timeout)`) counts as a sample below
    /// `sensitivity_dbm` rather than as no sample.
    pub censor_unheard: bool,
    /// Angular standard deviation at which the confidence is 1/2, rad (our choice: 0.35 rad).
    pub confidence_angle_rad: f64,
    /// Smallest spread of the sample positions across their weakest axis, m (our choice: 0.05 m;
    /// the corners alone spread 0.18 m).
    pub min_spread_m: f64,
}

impl Default for WorldFitConfig {
    fn default() -> Self {
        Self {
            window_m: 2.0,
            decay_m: 0.6,
            near_field_decay_fraction: 0.15,
            max_age_s: 60.0,
            min_travel_m: 0.3,
            merge_spacing_m: 0.03,
            merge_rotation_rad: 5.0_f64.to_radians(),
            cross_gradient_std_db_per_m: 0.7,
            magnitude_prior: true,
            learn_path_loss: true,
            path_loss: PathLossConfig::default(),
            prior_path_loss_exponent: 2.0,
            prior_rss_1m_dbm: -35.0,
            magnitude_rel_std: 0.3,
            initial_noise_std_db: 5.6,
            glm_iterations: 3,
            censor_unheard: true,
            confidence_angle_rad: 0.35,
            min_spread_m: 0.05,
        }
    }
}

/// Configuration of one DoA task.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct DoaConfig {
    /// Which estimator runs.
    pub estimator: EstimatorKind,
    /// Camera yaw relative to the robot's x axis, rad (the camera-frame DoA subtracts it).
    pub camera_yaw_rad: f64,
    /// Carrier wavelength, m: 0.125 m at 2.4 GHz (annex C footnote 3).
    pub wavelength_m: f64,
    /// Nominal RSS sampling rate, Hz, for the moving-average window rule (5 Hz, footnote 3).
    pub sample_rate_hz: f64,
    /// EWMA smoothing parameter alpha of annex C eq. 1. The reference calls it empirical; our
    /// choice of 0.5 halves the temporal noise with one sample of lag.
    pub ewma_alpha: f64,
    /// Moving-average window in wavelengths of travel (10 lambda, annex C §3.2).
    pub maf_wavelengths: f64,
    /// A reading older than this is stale, s (our choice: 1 s, five missed samples at 5 Hz).
    pub max_input_age_s: f64,
    /// Samples per adapter before its filter output is used (our choice: 5, one second).
    pub min_samples: u16,
    /// Weakest RSS the adapters report, dBm (their datasheet sensitivity; -95 dBm for 802.11b/g
    /// at 1 Mbit/s). With `fit.censor_unheard` an adapter that heard nothing was below it.
    pub sensitivity_dbm: f64,
    /// Gradient magnitude below which no direction is given, dB/m (our choice: 0.05 dB/m).
    pub min_gradient_db_per_m: f64,
    /// Tuning of the world-frame fit.
    pub fit: WorldFitConfig,
    /// The adapters' gain offsets from turns on the spot (world fit only).
    pub calibration: CalibrationConfig,
    /// The adapters, in the order of `WifiReadings`.
    pub adapters: heapless::Vec<AdapterGeometry, MAX_ADAPTERS>,
}

impl Default for DoaConfig {
    fn default() -> Self {
        Self {
            estimator: EstimatorKind::WorldFit,
            camera_yaw_rad: 0.0,
            wavelength_m: 0.125,
            sample_rate_hz: 5.0,
            ewma_alpha: 0.5,
            maf_wavelengths: 10.0,
            max_input_age_s: 1.0,
            min_samples: 5,
            sensitivity_dbm: -95.0,
            min_gradient_db_per_m: 0.05,
            fit: WorldFitConfig::default(),
            calibration: CalibrationConfig::default(),
            adapters: ugv_default_adapters().into_iter().collect(),
        }
    }
}

/// A configuration value out of its range: which key, and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConfigError {
    /// The offending key, as written in the TOML file.
    pub key: &'static str,
    /// What is wrong with it.
    pub reason: &'static str,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "doa config: `{}` {}", self.key, self.reason)
    }
}

impl core::error::Error for ConfigError {}

fn positive(key: &'static str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError {
            key,
            reason: "must be finite and > 0",
        })
    }
}

fn non_negative(key: &'static str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError {
            key,
            reason: "must be finite and >= 0",
        })
    }
}

impl DoaConfig {
    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !self.camera_yaw_rad.is_finite() {
            return Err(ConfigError {
                key: "camera_yaw_rad",
                reason: "must be finite",
            });
        }
        positive("wavelength_m", self.wavelength_m)?;
        positive("sample_rate_hz", self.sample_rate_hz)?;
        if !(self.ewma_alpha > 0.0 && self.ewma_alpha <= 1.0) {
            return Err(ConfigError {
                key: "ewma_alpha",
                reason: "must be in (0, 1]",
            });
        }
        positive("maf_wavelengths", self.maf_wavelengths)?;
        positive("max_input_age_s", self.max_input_age_s)?;
        non_negative("min_gradient_db_per_m", self.min_gradient_db_per_m)?;
        if !self.sensitivity_dbm.is_finite() {
            return Err(ConfigError {
                key: "sensitivity_dbm",
                reason: "must be finite",
            });
        }
        let f = &self.fit;
        positive("fit.window_m", f.window_m)?;
        positive("fit.max_age_s", f.max_age_s)?;
        non_negative("fit.min_travel_m", f.min_travel_m)?;
        if f.min_travel_m > f.window_m {
            return Err(ConfigError {
                key: "fit.min_travel_m",
                reason: "must not exceed fit.window_m",
            });
        }
        non_negative("fit.merge_spacing_m", f.merge_spacing_m)?;
        non_negative("fit.merge_rotation_rad", f.merge_rotation_rad)?;
        positive(
            "fit.cross_gradient_std_db_per_m",
            f.cross_gradient_std_db_per_m,
        )?;
        positive("fit.initial_noise_std_db", f.initial_noise_std_db)?;
        positive("fit.prior_path_loss_exponent", f.prior_path_loss_exponent)?;
        if !f.prior_rss_1m_dbm.is_finite() {
            return Err(ConfigError {
                key: "fit.prior_rss_1m_dbm",
                reason: "must be finite",
            });
        }
        non_negative("fit.magnitude_rel_std", f.magnitude_rel_std)?;
        positive("fit.decay_m", f.decay_m)?;
        non_negative("fit.near_field_decay_fraction", f.near_field_decay_fraction)?;
        positive("fit.confidence_angle_rad", f.confidence_angle_rad)?;
        non_negative("fit.min_spread_m", f.min_spread_m)?;
        let p = &f.path_loss;
        positive("fit.path_loss.spacing_m", p.spacing_m)?;
        if !(p.min_bearing_spread >= 0.0 && p.min_bearing_spread <= 0.5) {
            return Err(ConfigError {
                key: "fit.path_loss.min_bearing_spread",
                reason: "must be in [0, 0.5]",
            });
        }
        non_negative("fit.path_loss.min_distance_m", p.min_distance_m)?;
        positive("fit.path_loss.eta_anchor", p.eta_anchor)?;
        non_negative("fit.path_loss.eta_anchor_weight", p.eta_anchor_weight)?;
        let [lo, hi] = p.eta_range;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
            return Err(ConfigError {
                key: "fit.path_loss.eta_range",
                reason: "must be finite with 0 < low <= high",
            });
        }
        if !(p.bearing_forgetting > 0.0 && p.bearing_forgetting <= 1.0) {
            return Err(ConfigError {
                key: "fit.path_loss.bearing_forgetting",
                reason: "must be in (0, 1]",
            });
        }
        let c = &self.calibration;
        non_negative("calibration.max_speed_mps", c.max_speed_mps)?;
        positive("calibration.max_drift_m", c.max_drift_m)?;
        positive("calibration.min_turn_rad", c.min_turn_rad)?;
        positive("calibration.max_offset_db", c.max_offset_db)?;
        positive("calibration.decorrelation_m", c.decorrelation_m)?;
        if c.min_samples == 0 {
            return Err(ConfigError {
                key: "calibration.min_samples",
                reason: "must be >= 1",
            });
        }
        if self.adapters.is_empty() {
            return Err(ConfigError {
                key: "adapters",
                reason: "must list at least one adapter",
            });
        }
        for a in &self.adapters {
            if !(a.x_m.is_finite() && a.y_m.is_finite() && a.boresight_rad.is_finite()) {
                return Err(ConfigError {
                    key: "adapters.x_m",
                    reason: "offsets and boresight must be finite",
                });
            }
            if !a.antenna.is_valid() {
                return Err(ConfigError {
                    key: "adapters.antenna",
                    reason: "needs finite gains, front_to_back_db > 3 and a beamwidth in (0, 2 pi)",
                });
            }
        }
        let count = |p: AdapterPlacement| self.adapters.iter().filter(|a| a.placement == p).count();
        for p in [
            AdapterPlacement::FrontRight,
            AdapterPlacement::FrontLeft,
            AdapterPlacement::BackRight,
            AdapterPlacement::BackLeft,
            AdapterPlacement::Centre,
        ] {
            if count(p) > 1 {
                return Err(ConfigError {
                    key: "adapters.placement",
                    reason: "each placement may appear once",
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_ranges_are_checked() {
        assert_eq!(DoaConfig::default().validate(), Ok(()));
        let c = DoaConfig {
            ewma_alpha: 0.0,
            ..DoaConfig::default()
        };
        assert_eq!(c.validate().map_err(|e| e.key), Err("ewma_alpha"));
        let mut c = DoaConfig::default();
        c.fit.window_m = f64::NAN;
        assert_eq!(c.validate().map_err(|e| e.key), Err("fit.window_m"));
        let mut c = DoaConfig::default();
        let first = c.adapters[0];
        c.adapters[1] = first;
        assert_eq!(c.validate().map_err(|e| e.key), Err("adapters.placement"));
        let mut c = DoaConfig::default();
        c.fit.path_loss.eta_range = [3.0, 2.0];
        assert_eq!(
            c.validate().map_err(|e| e.key),
            Err("fit.path_loss.eta_range")
        );
        let mut c = DoaConfig::default();
        c.calibration.min_turn_rad = -1.0;
        assert_eq!(
            c.validate().map_err(|e| e.key),
            Err("calibration.min_turn_rad")
        );
    }
}
