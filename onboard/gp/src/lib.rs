//! Gaussian-process regression for the tactile explorer (annex D, "Active Exploration Using
//! Gaussian Random Fields and Gaussian Process Implicit Surfaces", §III, eqs. 1-5), shared by
//! the 2-D random field (terrain heights) and the 3-D implicit surface.
//!
//! - [`SeKernel`]: the squared-exponential covariance of eq. 5 and the observation noise.
//! - [`ExactGp`]: eqs. 3-4 on all training points (one Cholesky factor, O(N³)).
//! - [`LocalGp`]: each query conditioned on its k nearest training points, for the 5 000 -
//!   21 000 points of a visible surface (see its module doc for the approximation's error).
//! - [`fit_kernel`]: σ_c, σ_w, σ_n by maximising the log marginal likelihood.
//!
//! A planner-side library: it allocates freely and uses every core through `rayon`.

pub mod cholesky;
pub mod error;
pub mod exact;
pub mod fit;
pub mod kernel;
pub mod local;

pub use error::Error;
pub use exact::ExactGp;
pub use fit::{FitBounds, fit_kernel, fit_kernel_within};
pub use kernel::SeKernel;
pub use local::LocalGp;

/// A GP's prediction at one point: the posterior mean (eq. 3) and the latent variance without
/// observation noise (eq. 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Posterior mean, in the values' unit.
    pub mean: f64,
    /// Posterior variance of the latent function f (not of a noisy observation y), unit².
    pub var: f64,
}

/// Checks training points and values: as many of each, at least one, all finite.
pub(crate) fn check_training<const D: usize>(
    points: &[[f64; D]],
    values: &[f64],
) -> Result<(), Error> {
    if points.len() != values.len() {
        return Err(Error::LengthMismatch {
            points: points.len(),
            values: values.len(),
        });
    }
    if points.is_empty() {
        return Err(Error::Empty);
    }
    if let Some(i) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(Error::NotFinite { index: i });
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(Error::NotFinite { index: i });
    }
    Ok(())
}
