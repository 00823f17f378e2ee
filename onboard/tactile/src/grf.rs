//! The terrain's Gaussian random field (annex D §III-A, eqs. 1-5): a 2-D GP from the xy of the
//! visible surface's points P_VRS to their heights z, with the squared-exponential kernel of
//! eq. 5. Its variance (eq. 4) marks where the camera saw little: the ROI selector's criterion.
//!
//! The kernel is learned from the points by marginal likelihood ([`gp::fit_kernel`]), not
//! copied from a simulator; the prior mean is the median height. Inference is a
//! [`gp::LocalGp`] (k nearest points per query): an exact GP is O(N³) at N = 21 000.

use gp::{LocalGp, Prediction, SeKernel};

use crate::{Error, check_finite};

/// How the random field is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GrfConfig {
    /// Learn σ_c, σ_w, σ_n from the points (true), or use `kernel` as given (false).
    pub learn_kernel: bool,
    /// The kernel if not learned, else the optimiser's start. Default σ_c 5 cm (table-top
    /// relief), σ_w 5 cm (a few point spacings of a depth camera at 60 cm), σ_n 2 mm (its noise).
    pub kernel: SeKernel,
    /// Bounds of a learned σ_c, m. Default 1 cm - 0.5 m. The lower bound is the relief a gap
    /// may hide (holes, objects of centimetres): a table flat to the camera's noise would
    /// otherwise learn σ_c below σ_n, and a random field that sure of an unseen plane has no
    /// variance left to point at its gaps.
    pub sigma_c_bounds_m: (f64, f64),
    /// Bounds of a learned σ_w, m. Default 5 mm - 0.15 m: below the point spacing a GP cannot
    /// resolve anything; a flat surface would drive σ_w to the scene's size, where the
    /// variance no longer sees gaps of a few centimetres.
    pub length_bounds_m: (f64, f64),
    /// Training points per query of the local GP. Default 32: the local GP's mean is within
    /// 1 mm of the exact GP's on smooth terrain (gp tests) and a query costs ~20 µs of a core.
    pub neighbours: usize,
    /// Seed of the kernel fit's subsample.
    pub seed: u64,
}

impl Default for GrfConfig {
    fn default() -> Self {
        Self {
            learn_kernel: true,
            kernel: SeKernel {
                sigma_c: 0.05,
                length_m: 0.05,
                noise: 0.002,
            },
            sigma_c_bounds_m: (0.01, 0.5),
            length_bounds_m: (0.005, 0.15),
            neighbours: 32,
            seed: 1,
        }
    }
}

/// The fitted random field f_VRS: R² → R.
pub struct TerrainGrf {
    gp: LocalGp<2>,
    /// xy bounding box of the training points: [min_x, min_y], [max_x, max_y].
    bounds: [[f64; 2]; 2],
    median_z: f64,
}

impl TerrainGrf {
    /// Trains on P_VRS: (x, y) → z. Needs at least 8 points when learning the kernel, 1 else.
    pub fn fit(points: &[[f64; 3]], config: &GrfConfig) -> Result<Self, Error> {
        check_finite("point", points)?;
        if points.is_empty() {
            return Err(Error::TooFewPoints {
                what: "random field",
                got: 0,
                need: 1,
            });
        }
        let xy: Vec<[f64; 2]> = points.iter().map(|p| [p[0], p[1]]).collect();
        let z: Vec<f64> = points.iter().map(|p| p[2]).collect();
        let median_z = gp::fit::median(&z);
        let kernel = if config.learn_kernel {
            let bounds = gp::FitBounds {
                sigma_c: Some(config.sigma_c_bounds_m),
                length_m: Some(config.length_bounds_m),
                noise: None,
            };
            gp::fit_kernel_within(&xy, &z, config.kernel, config.seed, &bounds)?
        } else {
            config.kernel
        };
        let mut bounds = [[f64::INFINITY; 2], [f64::NEG_INFINITY; 2]];
        for p in &xy {
            for d in 0..2 {
                bounds[0][d] = bounds[0][d].min(p[d]);
                bounds[1][d] = bounds[1][d].max(p[d]);
            }
        }
        Ok(Self {
            gp: LocalGp::new(&xy, &z, median_z, kernel, config.neighbours)?,
            bounds,
            median_z,
        })
    }

    /// Mean height (eq. 3) and its latent variance (eq. 4) at (x, y).
    pub fn mean_var(&self, x: f64, y: f64) -> Prediction {
        self.gp.predict(&[x, y])
    }

    /// [`Self::mean_var`] at each xy, on all cores.
    pub fn predict_many(&self, xy: &[[f64; 2]]) -> Vec<Prediction> {
        self.gp.predict_many(xy)
    }

    /// The kernel in use (learned or given).
    pub fn kernel(&self) -> &SeKernel {
        self.gp.kernel()
    }

    /// xy bounding box of the training points, [min, max].
    pub fn bounds(&self) -> [[f64; 2]; 2] {
        self.bounds
    }

    /// Median height of the training points (the prior mean).
    pub fn median_z(&self) -> f64 {
        self.median_z
    }
}
