//! The exact GP of annex D eqs. 1-4: one Cholesky factor of K + σ_n² I over all N training
//! points, O(N³) once and O(N²) per variance query. Feasible to a few thousand points; the
//! reference for [`crate::LocalGp`] and the objective of [`crate::fit_kernel`].

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::{Error, Prediction, SeKernel, check_training};

/// A GP conditioned on all its training points, with a constant prior mean.
pub struct ExactGp<const D: usize> {
    points: Vec<[f64; D]>,
    kernel: SeKernel,
    prior_mean: f64,
    /// Lower Cholesky factor of K + σ_n² I.
    chol: nalgebra::Cholesky<f64, nalgebra::Dyn>,
    /// (K + σ_n² I)⁻¹ (y − m).
    alpha: DVector<f64>,
    /// y − m, kept for the marginal likelihood.
    centred: DVector<f64>,
}

/// K + σ_n² I over `points`, with a jitter `extra` added to the diagonal.
pub(crate) fn covariance<const D: usize>(
    points: &[[f64; D]],
    kernel: &SeKernel,
    extra: f64,
) -> DMatrix<f64> {
    let n = points.len();
    let noise = kernel.noise * kernel.noise + extra;
    DMatrix::from_fn(n, n, |i, j| {
        kernel.cov(&points[i], &points[j]) + if i == j { noise } else { 0.0 }
    })
}

/// The Cholesky factor of K + σ_n² I, with a growing jitter if needed.
pub(crate) fn factor<const D: usize>(
    points: &[[f64; D]],
    kernel: &SeKernel,
) -> Result<nalgebra::Cholesky<f64, nalgebra::Dyn>, Error> {
    let mut jitter = 0.0;
    for _ in 0..6 {
        if let Some(c) = covariance(points, kernel, jitter).cholesky() {
            return Ok(c);
        }
        jitter = if jitter == 0.0 {
            1e-10 * kernel.prior_var()
        } else {
            jitter * 100.0
        };
    }
    Err(Error::NotPositiveDefinite { n: points.len() })
}

impl<const D: usize> ExactGp<D> {
    /// Conditions on `points` → `values` with the constant prior mean `prior_mean` (e.g. the
    /// values' median) and `kernel`.
    pub fn new(
        points: &[[f64; D]],
        values: &[f64],
        prior_mean: f64,
        kernel: SeKernel,
    ) -> Result<Self, Error> {
        check_training(points, values)?;
        kernel.validate()?;
        if !prior_mean.is_finite() {
            return Err(Error::NotFinite { index: 0 });
        }
        let chol = factor(points, &kernel)?;
        let centred = DVector::from_iterator(values.len(), values.iter().map(|v| v - prior_mean));
        let alpha = chol.solve(&centred);
        Ok(Self {
            points: points.to_vec(),
            kernel,
            prior_mean,
            chol,
            alpha,
            centred,
        })
    }

    /// Mean (eq. 3, plus the prior mean) and latent variance (eq. 4) at `x`.
    pub fn predict(&self, x: &[f64; D]) -> Prediction {
        let k_star = DVector::from_iterator(
            self.points.len(),
            self.points.iter().map(|p| self.kernel.cov(p, x)),
        );
        let mean = self.prior_mean + k_star.dot(&self.alpha);
        let v = self
            .chol
            .l_dirty()
            .solve_lower_triangular(&k_star)
            .unwrap_or_else(|| DVector::zeros(self.points.len()));
        // Clamped: rounding can take k** − vᵀv a hair below zero next to a training point.
        let var = (self.kernel.prior_var() - v.norm_squared()).max(0.0);
        Prediction { mean, var }
    }

    /// [`Self::predict`] at each point, on all cores.
    pub fn predict_many(&self, xs: &[[f64; D]]) -> Vec<Prediction> {
        xs.par_iter().map(|x| self.predict(x)).collect()
    }

    /// log p(y | X) = −½ (y−m)ᵀ(K+σ_n²I)⁻¹(y−m) − ½ log|K+σ_n²I| − N/2 log 2π.
    pub fn log_marginal_likelihood(&self) -> f64 {
        let n = self.points.len() as f64;
        let log_det: f64 = self
            .chol
            .l_dirty()
            .diagonal()
            .iter()
            .map(|d| 2.0 * d.ln())
            .sum();
        -0.5 * self.centred.dot(&self.alpha)
            - 0.5 * log_det
            - 0.5 * n * (2.0 * std::f64::consts::PI).ln()
    }

    /// The kernel it was built with.
    pub fn kernel(&self) -> &SeKernel {
        &self.kernel
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KERNEL: SeKernel = SeKernel {
        sigma_c: 1.0,
        length_m: 0.5,
        noise: 0.01,
    };

    #[test]
    fn interpolates_its_data_and_reverts_to_the_prior_far_away() {
        let points = [[0.0], [0.3], [0.6]];
        let values = [1.0, 2.0, 1.5];
        let gp = ExactGp::new(&points, &values, 1.0, KERNEL).expect("gp");
        let at = gp.predict(&[0.3]);
        assert!((at.mean - 2.0).abs() < 0.01, "{at:?}");
        assert!(at.var < 1e-3, "{at:?}");
        let far = gp.predict(&[10.0]);
        assert!((far.mean - 1.0).abs() < 1e-9, "{far:?}");
        assert!((far.var - 1.0).abs() < 1e-9, "{far:?}");
    }

    #[test]
    fn one_point_matches_the_closed_form() {
        // Posterior of one noisy observation: mean = m + k/(σ_c²+σ_n²)(y−m), var = σ_c² − k²/(σ_c²+σ_n²).
        let gp = ExactGp::new(&[[0.0, 0.0]], &[2.0], 0.0, KERNEL).expect("gp");
        let x = [0.2, 0.1];
        let k = KERNEL.cov(&[0.0, 0.0], &x);
        let s = 1.0 + 0.01f64.powi(2);
        let p = gp.predict(&x);
        assert!((p.mean - k / s * 2.0).abs() < 1e-12);
        assert!((p.var - (1.0 - k * k / s)).abs() < 1e-12);
        let lml = -0.5 * 4.0 / s - 0.5 * s.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln();
        assert!((gp.log_marginal_likelihood() - lml).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_input() {
        assert_eq!(
            ExactGp::<1>::new(&[], &[], 0.0, KERNEL).err(),
            Some(Error::Empty)
        );
        assert!(matches!(
            ExactGp::new(&[[f64::NAN]], &[1.0], 0.0, KERNEL),
            Err(Error::NotFinite { index: 0 })
        ));
        assert!(matches!(
            ExactGp::new(&[[0.0]], &[1.0, 2.0], 0.0, KERNEL),
            Err(Error::LengthMismatch { .. })
        ));
        let bad = SeKernel {
            length_m: 0.0,
            ..KERNEL
        };
        assert!(matches!(
            ExactGp::new(&[[0.0]], &[1.0], 0.0, bad),
            Err(Error::BadKernel { .. })
        ));
    }
}
