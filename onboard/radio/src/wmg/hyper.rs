//! GRF hyperparameters and the squared-exponential kernel (annex B eqs. 4 and 6).

use serde::{Deserialize, Serialize};

use crate::geom::{Point, dist2};

/// Hyperparameters of the radio map: constant mean C (eq. 6), kernel amplitude σ_c and width σ_w
/// (eq. 4), and observation noise σ_n (eq. 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Hyper {
    /// Constant prior mean C, dBm.
    pub mean_dbm: f64,
    /// Kernel amplitude σ_c, dB.
    pub sigma_c_db: f64,
    /// Kernel width σ_w, m.
    pub sigma_w_m: f64,
    /// Observation noise σ_n, dB.
    pub sigma_n_db: f64,
}

impl Default for Hyper {
    /// A neutral start we chose for WiFi at 2.4 GHz: mean -70 dBm, ±10 dB variation over about
    /// 5 m, 2 dB noise (annex B §IV uses σ = 2 dB shadowing).
    fn default() -> Self {
        Self {
            mean_dbm: -70.0,
            sigma_c_db: 10.0,
            sigma_w_m: 5.0,
            sigma_n_db: 2.0,
        }
    }
}

impl Hyper {
    /// Checks that every value is finite and the scales are positive.
    pub fn validate(&self) -> Result<(), String> {
        let all = [
            self.mean_dbm,
            self.sigma_c_db,
            self.sigma_w_m,
            self.sigma_n_db,
        ];
        if all.iter().any(|v| !v.is_finite()) {
            return Err(format!("hyperparameters must be finite, got {self}"));
        }
        if self.sigma_c_db <= 0.0 || self.sigma_w_m <= 0.0 || self.sigma_n_db <= 0.0 {
            return Err(format!("σ_c, σ_w and σ_n must be positive, got {self}"));
        }
        Ok(())
    }

    /// Prior variance of the latent field, σ_c², dB².
    pub fn signal_var(&self) -> f64 {
        self.sigma_c_db * self.sigma_c_db
    }

    /// Observation noise variance σ_n², dB².
    pub fn noise_var(&self) -> f64 {
        self.sigma_n_db * self.sigma_n_db
    }

    /// k(a, b) = σ_c² exp(-|a - b|² / σ_w²) // annex B eq. 4
    pub fn kernel(&self, a: Point, b: Point) -> f64 {
        self.signal_var() * (-dist2(a, b) / (self.sigma_w_m * self.sigma_w_m)).exp()
    }
}

impl core::fmt::Display for Hyper {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "C = {} dBm, σ_c = {} dB, σ_w = {} m, σ_n = {} dB",
            self.mean_dbm, self.sigma_c_db, self.sigma_w_m, self.sigma_n_db
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_follows_eq4() {
        let h = Hyper {
            mean_dbm: -60.0,
            sigma_c_db: 3.0,
            sigma_w_m: 2.0,
            sigma_n_db: 1.0,
        };
        assert!((h.kernel([0.0, 0.0], [0.0, 0.0]) - 9.0).abs() < 1e-12);
        // |d|² = σ_w² gives σ_c² / e.
        let k = h.kernel([1.0, 1.0], [1.0 + 2.0, 1.0]);
        assert!((k - 9.0 / std::f64::consts::E).abs() < 1e-12);
    }

    #[test]
    fn validate_rejects_bad_values() {
        assert!(Hyper::default().validate().is_ok());
        assert!(
            Hyper {
                sigma_w_m: 0.0,
                ..Hyper::default()
            }
            .validate()
            .is_err()
        );
        assert!(
            Hyper {
                mean_dbm: f64::NAN,
                ..Hyper::default()
            }
            .validate()
            .is_err()
        );
    }
}
