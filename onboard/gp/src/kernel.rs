//! The squared-exponential covariance of annex D eq. 5, k(a, b) = σ_c² exp(−|a − b|² / σ_w²)
//! (no factor 2 under σ_w², as printed), and the observation noise σ_n of eq. 1.

use crate::Error;

/// Squared-exponential kernel hyperparameters (eq. 5) and observation noise (eq. 1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeKernel {
    /// σ_c: the signal's standard deviation, in the values' unit.
    pub sigma_c: f64,
    /// σ_w: the length scale, m.
    pub length_m: f64,
    /// σ_n: the observation noise's standard deviation, in the values' unit.
    pub noise: f64,
}

impl SeKernel {
    /// k(a, b) of eq. 5.
    #[inline]
    pub fn cov<const D: usize>(&self, a: &[f64; D], b: &[f64; D]) -> f64 {
        self.cov_sq(sq_dist(a, b))
    }

    /// k for a squared distance |a − b|².
    #[inline]
    pub fn cov_sq(&self, d2: f64) -> f64 {
        self.sigma_c * self.sigma_c * (-d2 / (self.length_m * self.length_m)).exp()
    }

    /// k(a, a) = σ_c², the prior variance.
    pub fn prior_var(&self) -> f64 {
        self.sigma_c * self.sigma_c
    }

    /// Err unless all three hyperparameters are positive and finite (σ_n may be 0).
    pub fn validate(&self) -> Result<(), Error> {
        let positive = |name, value: f64, allow_zero: bool| {
            if value.is_finite() && (value > 0.0 || (allow_zero && value == 0.0)) {
                Ok(())
            } else {
                Err(Error::BadKernel { name, value })
            }
        };
        positive("sigma_c", self.sigma_c, false)?;
        positive("length_m", self.length_m, false)?;
        positive("noise", self.noise, true)
    }
}

/// |a − b|².
#[inline]
pub fn sq_dist<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}
