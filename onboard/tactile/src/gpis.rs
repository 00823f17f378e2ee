//! The Gaussian process implicit surface Ψ_VRS: R³ → R (annex D §III-B, eq. 6, §IV-A, §IV-B).
//!
//! Training set: every point of P_VRS labelled 0, plus N/5 above (+1) and N/5 below (−1)
//! artificial points, copies of uniformly (seeded) drawn points of P_VRS with z raised or
//! lowered by `offset_m` (§IV-A, footnote 3); then each touch's tactile points ([`Gpis::update`]).
//! The kernel is eq. 5's (§III-B: "the same rbf covariance function").
//!
//! The prior mean is our choice, not the reference's (which states none): a constant prior
//! makes every point far from the data sit at that constant, so in a gap (where the surface is
//! unknown) the zero level set is undefined or everywhere. We take the random field's terrain
//! as the prior, m(x, y, z) = clamp((z − μ_GRF(x, y)) / offset_m, −1, 1): +1 above it, −1 below,
//! 0 on it, the same scale as the labels of eq. 6 and exactly the label of the artificial
//! points. The GP models the residual y − m (a GP with a mean function); the implicit surface
//! falls back to the GRF's DEM where there are no data, and the tactile points carve it.
//!
//! Inference is a [`gp::LocalGp`] over the residuals: N is 5 000 - 21 000 visual points, 1.4 N
//! with the artificial ones, plus the tactile ones. Beyond `cutoff_lengths` σ_w from any
//! training point the residual's weight is below exp(−cutoff²) and the prediction is the prior
//! (no k-nearest solve), which makes dense grids over mostly empty volumes cheap.

use std::sync::Arc;

use gp::{LocalGp, Prediction, SeKernel};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::grf::TerrainGrf;
use crate::tactile_points::TactilePoint;
use crate::{Error, check_finite, check_positive};

/// How the implicit surface is built.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpisConfig {
    /// Eq. 5's kernel over R³ for labels in [−1, 1]. Default σ_c 1 (the labels' scale), σ_w
    /// 2 cm (2.5 tactile grids, 3 point spacings: a touch reshapes the surface that far),
    /// σ_n 0.1 (labels are exact, but the visual points carry ~1-2 mm of noise over 2 cm).
    pub kernel: SeKernel,
    /// z offset of the artificial above / below points and the prior's scale, m. Default 2 cm,
    /// as σ_w: the label changes by 1 over one length scale.
    pub offset_m: f64,
    /// Fraction of N drawn for each of the above and below sets. Default 0.2 (N/5, §IV-A).
    pub artificial_fraction: f64,
    /// Training points per query of the local GP. Default 32, as the random field's.
    pub neighbours: usize,
    /// Queries farther than this many σ_w from every training point take the prior. Default 3
    /// (residual weight < e⁻⁹ ≈ 1e-4).
    pub cutoff_lengths: f64,
    /// Seed of the artificial points' draw.
    pub seed: u64,
}

impl Default for GpisConfig {
    fn default() -> Self {
        Self {
            kernel: SeKernel {
                sigma_c: 1.0,
                length_m: 0.02,
                noise: 0.1,
            },
            offset_m: 0.02,
            artificial_fraction: 0.2,
            neighbours: 32,
            cutoff_lengths: 3.0,
            seed: 1,
        }
    }
}

/// The implicit surface: Ψ < 0 below (inside), 0 on, > 0 above the surface.
pub struct Gpis {
    residual: LocalGp<3>,
    grf: Arc<TerrainGrf>,
    offset_m: f64,
    cutoff2: f64,
}

impl Gpis {
    /// Trains on P_VRS (labelled 0) and the artificial above / below points.
    pub fn new(
        points: &[[f64; 3]],
        grf: Arc<TerrainGrf>,
        config: &GpisConfig,
    ) -> Result<Self, Error> {
        check_finite("point", points)?;
        check_positive("offset_m", config.offset_m)?;
        check_positive("cutoff_lengths", config.cutoff_lengths)?;
        if !(0.0..=1.0).contains(&config.artificial_fraction) {
            return Err(Error::BadParameter {
                name: "artificial_fraction",
                value: config.artificial_fraction,
            });
        }
        if points.is_empty() {
            return Err(Error::TooFewPoints {
                what: "implicit surface",
                got: 0,
                need: 1,
            });
        }
        config.kernel.validate()?;
        let n = points.len();
        let extra = (n as f64 * config.artificial_fraction).round() as usize;
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let mut train: Vec<[f64; 3]> = Vec::with_capacity(n + 2 * extra);
        let mut labels: Vec<f64> = Vec::with_capacity(n + 2 * extra);
        train.extend_from_slice(points);
        labels.resize(n, 0.0);
        for (dz, label) in [(config.offset_m, 1.0), (-config.offset_m, -1.0)] {
            for _ in 0..extra {
                let p = points[rng.random_range(0..n)];
                train.push([p[0], p[1], p[2] + dz]);
                labels.push(label);
            }
        }
        let residuals = residuals(&grf, config.offset_m, &train, &labels);
        let residual = LocalGp::new(&train, &residuals, 0.0, config.kernel, config.neighbours)?;
        let cutoff = config.cutoff_lengths * config.kernel.length_m;
        Ok(Self {
            residual,
            grf,
            offset_m: config.offset_m,
            cutoff2: cutoff * cutoff,
        })
    }

    /// Adds one touch's tactile points (§IV-B: "we train again the GPIS model alone").
    pub fn update(&mut self, points: &[TactilePoint]) -> Result<(), Error> {
        let xs: Vec<[f64; 3]> = points.iter().map(|p| p.position).collect();
        check_finite("tactile point", &xs)?;
        let labels: Vec<f64> = points.iter().map(|p| p.label.value()).collect();
        let r = residuals(&self.grf, self.offset_m, &xs, &labels);
        self.residual.insert(&xs, &r)?;
        Ok(())
    }

    /// The prior mean at height `z` over a terrain of mean height `grf_mean`.
    pub fn prior(&self, z: f64, grf_mean: f64) -> f64 {
        prior(self.offset_m, z, grf_mean)
    }

    /// Ψ's posterior mean at `x`.
    pub fn mean(&self, x: &[f64; 3]) -> f64 {
        self.predict(x).mean
    }

    /// [`Self::mean`] at each point (e.g. Algorithm 1's [`test_set`]), on all cores.
    pub fn mean_many(&self, xs: &[[f64; 3]]) -> Vec<f64> {
        xs.par_iter().map(|x| self.mean(x)).collect()
    }

    /// Ψ's posterior mean and the residual's latent variance at `x`.
    pub fn predict(&self, x: &[f64; 3]) -> Prediction {
        let mu = self.grf.mean_var(x[0], x[1]).mean;
        self.predict_over(x, mu)
    }

    /// [`Self::predict`] with the terrain's mean at x's xy already known.
    fn predict_over(&self, x: &[f64; 3], grf_mean: f64) -> Prediction {
        let prior = self.prior(x[2], grf_mean);
        if self.residual.nearest_sq_dist(x) > self.cutoff2 {
            return Prediction {
                mean: prior,
                var: self.residual.kernel().prior_var(),
            };
        }
        let r = self.residual.predict(x);
        Prediction {
            mean: prior + r.mean,
            var: r.var,
        }
    }

    /// Ψ's mean along the vertical line at (x, y), at heights `zs`: one random-field query.
    pub fn column(&self, x: f64, y: f64, zs: &[f64]) -> Vec<f64> {
        let mu = self.grf.mean_var(x, y).mean;
        zs.iter()
            .map(|&z| self.predict_over(&[x, y, z], mu).mean)
            .collect()
    }

    /// Training points so far (visual, artificial and tactile).
    pub fn len(&self) -> usize {
        self.residual.len()
    }

    /// Never true once built.
    pub fn is_empty(&self) -> bool {
        self.residual.is_empty()
    }

    /// The random field it takes its prior from.
    pub fn grf(&self) -> &TerrainGrf {
        &self.grf
    }
}

fn prior(offset_m: f64, z: f64, grf_mean: f64) -> f64 {
    ((z - grf_mean) / offset_m).clamp(-1.0, 1.0)
}

/// Labels minus the prior at each point (one random-field query per point, on all cores).
fn residuals(grf: &TerrainGrf, offset_m: f64, xs: &[[f64; 3]], labels: &[f64]) -> Vec<f64> {
    let xy: Vec<[f64; 2]> = xs.iter().map(|p| [p[0], p[1]]).collect();
    let mu = grf.predict_many(&xy);
    xs.iter()
        .zip(labels)
        .zip(&mu)
        .map(|((p, l), m)| l - prior(offset_m, p[2], m.mean))
        .collect()
}

/// Most points [`test_set`] returns.
pub const MAX_TEST_POINTS: usize = 20_000_000;

/// Algorithm 1 (GENERATESUBSET): a 2-D grid of `spacing_m` over the random field's xy bounds;
/// at each node x the GRF's mean f and variance V; heights from f − (m·V + τ_v) while below
/// f + (m·V + τ_v), in steps of `delta_y_m`. (m·V is m² times m's unit: choose m so that m·V
/// is metres.)
pub fn test_set(
    grf: &TerrainGrf,
    spacing_m: f64,
    m: f64,
    tau_v_m: f64,
    delta_y_m: f64,
) -> Result<Vec<[f64; 3]>, Error> {
    check_positive("spacing_m", spacing_m)?;
    check_positive("delta_y_m", delta_y_m)?;
    if !(m >= 0.0 && m.is_finite()) {
        return Err(Error::BadParameter {
            name: "m",
            value: m,
        });
    }
    if !(tau_v_m >= 0.0 && tau_v_m.is_finite()) {
        return Err(Error::BadParameter {
            name: "tau_v_m",
            value: tau_v_m,
        });
    }
    let [lo, hi] = grf.bounds();
    let nx = ((hi[0] - lo[0]) / spacing_m).floor() as usize + 1;
    let ny = ((hi[1] - lo[1]) / spacing_m).floor() as usize + 1;
    if nx.saturating_mul(ny) > MAX_TEST_POINTS {
        return Err(Error::GridTooLarge {
            cells: nx.saturating_mul(ny),
            limit: MAX_TEST_POINTS,
        });
    }
    let grid: Vec<[f64; 2]> = (0..ny)
        .flat_map(|j| {
            (0..nx).map(move |i| [lo[0] + i as f64 * spacing_m, lo[1] + j as f64 * spacing_m])
        })
        .collect();
    let predictions = grf.predict_many(&grid);
    let mut out = Vec::new();
    for (x, p) in grid.iter().zip(&predictions) {
        let half = m * p.var + tau_v_m;
        let mut y = p.mean - half;
        while y < p.mean + half {
            out.push([x[0], x[1], y]);
            if out.len() > MAX_TEST_POINTS {
                return Err(Error::GridTooLarge {
                    cells: out.len(),
                    limit: MAX_TEST_POINTS,
                });
            }
            y += delta_y_m;
        }
    }
    Ok(out)
}
