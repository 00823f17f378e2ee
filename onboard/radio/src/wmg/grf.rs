//! The Gaussian random field over (x, y): training set, incremental factor, predictions
//! (annex B eqs. 3, 7-9).

use crate::geom::Point;
use crate::wmg::cholesky::{NotPositiveDefinite, PackedCholesky, dot};
use crate::wmg::hyper::Hyper;

/// Posterior prediction of the RSS at a point (annex B eq. 7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// Posterior mean f̄_* (eq. 8), dBm.
    pub mean_dbm: f64,
    /// Posterior variance V\[f_*\] of the latent field (eq. 9, noise excluded), dB².
    pub var_db2: f64,
}

/// Why a GRF operation failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GrfError {
    /// A sample had a non-finite coordinate or value.
    #[error("invalid sample at ({x}, {y}) with value {value}: coordinates and RSS must be finite")]
    InvalidSample {
        /// x, m.
        x: f64,
        /// y, m.
        y: f64,
        /// RSS, dBm.
        value: f64,
    },
    /// The hyperparameters were unusable.
    #[error("invalid hyperparameters: {0}")]
    InvalidHyper(String),
    /// The covariance lost positive definiteness (duplicate points with tiny noise).
    #[error("GRF covariance: {0}")]
    NotPositiveDefinite(#[from] NotPositiveDefinite),
}

/// A GRF with constant mean C (eq. 6) and the eq. 4 kernel, conditioned on its training set.
#[derive(Debug, Clone)]
pub struct Grf {
    hyper: Hyper,
    xs: Vec<Point>,
    ys: Vec<f64>,
    chol: PackedCholesky,
    /// z = L⁻¹ (y - C), extended in O(n) by a push.
    z: Vec<f64>,
    /// α = (K + σ_n² I)⁻¹ (y - C) = L⁻ᵀ z, kept current after every change.
    alpha: Vec<f64>,
}

impl Grf {
    /// An empty field with the given hyperparameters.
    pub fn new(hyper: Hyper) -> Result<Self, GrfError> {
        hyper.validate().map_err(GrfError::InvalidHyper)?;
        Ok(Self {
            hyper,
            xs: Vec::new(),
            ys: Vec::new(),
            chol: PackedCholesky::new(),
            z: Vec::new(),
            alpha: Vec::new(),
        })
    }

    /// A field conditioned on `points` and `values`, factored from scratch.
    pub fn with_samples(hyper: Hyper, points: &[Point], values: &[f64]) -> Result<Self, GrfError> {
        let mut g = Self::new(hyper)?;
        for (p, v) in points.iter().zip(values) {
            check_sample(*p, *v)?;
        }
        let n = points.len().min(values.len());
        g.xs = points[..n].to_vec();
        g.ys = values[..n].to_vec();
        g.refactor()?;
        Ok(g)
    }

    /// The hyperparameters in use.
    pub fn hyper(&self) -> Hyper {
        self.hyper
    }

    /// Number of training samples.
    pub fn len(&self) -> usize {
        self.xs.len()
    }

    /// True when the training set is empty.
    pub fn is_empty(&self) -> bool {
        self.xs.is_empty()
    }

    /// Training positions, m.
    pub fn points(&self) -> &[Point] {
        &self.xs
    }

    /// Training RSS values, dBm.
    pub fn values(&self) -> &[f64] {
        &self.ys
    }

    /// The current Cholesky factor of K + σ_n² I.
    pub fn cholesky(&self) -> &PackedCholesky {
        &self.chol
    }

    /// α = (K + σ_n² I)⁻¹ (y - C).
    pub fn alpha(&self) -> &[f64] {
        &self.alpha
    }

    /// Adds one sample with a rank-one append of the factor: O(n²), no refit.
    pub fn push(&mut self, p: Point, value: f64) -> Result<(), GrfError> {
        check_sample(p, value)?;
        let h = self.hyper;
        let cross: Vec<f64> = self.xs.iter().map(|q| h.kernel(*q, p)).collect();
        self.chol.append(&cross, h.signal_var() + h.noise_var())?;
        self.xs.push(p);
        self.ys.push(value);
        // The new row of L extends z by one forward-substitution step.
        let n = self.xs.len() - 1;
        let row = self.chol.row(n);
        let zn = (value - h.mean_dbm - dot(&row[..n], &self.z)) / row[n];
        self.z.push(zn);
        self.alpha = self.z.clone();
        self.chol.backward_in_place(&mut self.alpha);
        Ok(())
    }

    /// Removes sample `k` (out-of-range indices are ignored) with an O(n²) rank-one update of
    /// the trailing block of the factor.
    pub fn remove(&mut self, k: usize) {
        if k >= self.xs.len() {
            return;
        }
        self.chol.remove(k);
        self.xs.remove(k);
        self.ys.remove(k);
        self.update_alpha();
    }

    /// Replaces the hyperparameters and refactors from scratch (O(n³)).
    pub fn set_hyper(&mut self, hyper: Hyper) -> Result<(), GrfError> {
        hyper.validate().map_err(GrfError::InvalidHyper)?;
        let old = self.hyper;
        self.hyper = hyper;
        if let Err(e) = self.refactor() {
            self.hyper = old;
            self.refactor()?;
            return Err(e);
        }
        Ok(())
    }

    /// Factors K + σ_n² I from scratch (O(n³)).
    pub fn refactor(&mut self) -> Result<(), GrfError> {
        let h = self.hyper;
        let xs = &self.xs;
        let nv = h.noise_var();
        self.chol = PackedCholesky::factor(xs.len(), |i, j| {
            h.kernel(xs[i], xs[j]) + if i == j { nv } else { 0.0 }
        })?;
        self.update_alpha();
        Ok(())
    }

    fn update_alpha(&mut self) {
        let c = self.hyper.mean_dbm;
        let mut z: Vec<f64> = self.ys.iter().map(|y| y - c).collect();
        self.chol.forward_in_place(&mut z);
        let mut a = z.clone();
        self.chol.backward_in_place(&mut a);
        self.z = z;
        self.alpha = a;
    }

    /// Posterior mean only (eq. 8), O(n).
    pub fn predict_mean(&self, p: Point) -> f64 {
        let h = self.hyper;
        h.mean_dbm
            + self
                .xs
                .iter()
                .zip(&self.alpha)
                .map(|(q, a)| h.kernel(*q, p) * a)
                .sum::<f64>()
    }

    /// Posterior mean and variance (eqs. 8-9), O(n²).
    pub fn predict(&self, p: Point) -> Prediction {
        let h = self.hyper;
        let mut k: Vec<f64> = self.xs.iter().map(|q| h.kernel(*q, p)).collect();
        let mean = h.mean_dbm + dot(&k, &self.alpha);
        self.chol.forward_in_place(&mut k);
        Prediction {
            mean_dbm: mean,
            var_db2: (h.signal_var() - dot(&k, &k)).max(0.0),
        }
    }

    /// Predictions at many points (eqs. 8-9): the same numbers as [`Grf::predict`], computed a
    /// block of points at a time so that the triangular solve runs over contiguous rows.
    pub fn predict_many(&self, points: &[Point]) -> Vec<Prediction> {
        // 128 points × n rows stays in L2 cache for n up to ~1000.
        const BLOCK: usize = 128;
        let (h, n) = (self.hyper, self.xs.len());
        let mut out = Vec::with_capacity(points.len());
        let mut v = Vec::new();
        for block in points.chunks(BLOCK) {
            let m = block.len();
            // v (n × m, row-major) = K(X, block), then L⁻¹ applied in place.
            v.clear();
            for q in &self.xs {
                v.extend(block.iter().map(|p| h.kernel(*q, *p)));
            }
            let mut mean = vec![h.mean_dbm; m];
            for (row, a) in v.chunks_exact(m).zip(&self.alpha) {
                mean.iter_mut().zip(row).for_each(|(s, k)| *s += a * k);
            }
            for i in 0..n {
                let (done, rest) = v.split_at_mut(i * m);
                let vi = &mut rest[..m];
                for (k, lik) in self.chol.row(i)[..i].iter().enumerate() {
                    let vk = &done[k * m..(k + 1) * m];
                    vi.iter_mut().zip(vk).for_each(|(a, b)| *a -= lik * b);
                }
                let d = self.chol.get(i, i);
                vi.iter_mut().for_each(|a| *a /= d);
            }
            let mut reduction = vec![0.0; m];
            for row in v.chunks_exact(m) {
                reduction.iter_mut().zip(row).for_each(|(s, x)| *s += x * x);
            }
            out.extend(
                mean.into_iter()
                    .zip(reduction)
                    .map(|(mean_dbm, r)| Prediction {
                        mean_dbm,
                        var_db2: (h.signal_var() - r).max(0.0),
                    }),
            );
        }
        out
    }

    /// log p(y | X, θ) = -½ (y-C)ᵀα - ½ log det(K + σ_n² I) - n/2 log 2π.
    pub fn log_marginal_likelihood(&self) -> f64 {
        let c = self.hyper.mean_dbm;
        let fit: f64 = self
            .ys
            .iter()
            .zip(&self.alpha)
            .map(|(y, a)| (y - c) * a)
            .sum();
        let n = self.xs.len() as f64;
        -0.5 * fit - 0.5 * self.chol.log_det() - 0.5 * n * (2.0 * std::f64::consts::PI).ln()
    }
}

fn check_sample(p: Point, value: f64) -> Result<(), GrfError> {
    if p[0].is_finite() && p[1].is_finite() && value.is_finite() {
        Ok(())
    } else {
        Err(GrfError::InvalidSample {
            x: p[0],
            y: p[1],
            value,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::radio_model::{LogDistanceAp, standard_normal as normal};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    #[test]
    fn incremental_factor_equals_refactoring() {
        let h = Hyper {
            mean_dbm: -60.0,
            sigma_c_db: 8.0,
            sigma_w_m: 3.0,
            sigma_n_db: 1.5,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut g = Grf::new(h).expect("valid");
        for _ in 0..80 {
            let p = [rng.random::<f64>() * 20.0, rng.random::<f64>() * 20.0];
            g.push(p, -60.0 + 5.0 * normal(&mut rng)).expect("pd");
        }
        for k in [40usize, 0, 77, 13, 13] {
            g.remove(k);
        }
        let fresh = Grf::with_samples(h, g.points(), g.values()).expect("pd");
        let n = g.len();
        let mut worst: f64 = 0.0;
        for i in 0..n {
            for j in 0..=i {
                worst = worst.max((g.cholesky().get(i, j) - fresh.cholesky().get(i, j)).abs());
            }
        }
        assert!(worst < 1e-9, "incremental factor differs by {worst}");
        let worst_alpha = g
            .alpha()
            .iter()
            .zip(fresh.alpha())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst_alpha < 1e-9, "α differs by {worst_alpha}");
        let lml = (g.log_marginal_likelihood() - fresh.log_marginal_likelihood()).abs();
        assert!(lml < 1e-9);
    }

    #[test]
    fn recovers_a_log_distance_field() {
        // A 40 m × 40 m area with an AP in one corner (eq. 1, η = 3) and 2 dB noise.
        let ap = LogDistanceAp {
            position: [35.0, 38.0],
            ..LogDistanceAp::default()
        };
        let h = Hyper {
            mean_dbm: -75.0,
            sigma_c_db: 10.0,
            sigma_w_m: 8.0,
            sigma_n_db: 2.0,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut g = Grf::new(h).expect("valid");
        for _ in 0..250 {
            let p = [rng.random::<f64>() * 40.0, rng.random::<f64>() * 40.0];
            g.push(p, ap.mean_rss(p, None) + 2.0 * normal(&mut rng))
                .expect("pd");
        }
        let mut se = 0.0;
        let m = 200;
        for _ in 0..m {
            let p = [
                2.0 + rng.random::<f64>() * 36.0,
                2.0 + rng.random::<f64>() * 36.0,
            ];
            let e = g.predict(p).mean_dbm - ap.mean_rss(p, None);
            se += e * e;
        }
        let rmse = (se / m as f64).sqrt();
        // Below the 2 dB measurement noise: the field averages noise out.
        assert!(rmse < 1.5, "held-out RMSE {rmse} dB");
    }

    #[test]
    fn batched_predictions_equal_single_ones() {
        let h = Hyper::default();
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let xs: Vec<Point> = (0..70)
            .map(|_| [rng.random::<f64>() * 15.0, rng.random::<f64>() * 15.0])
            .collect();
        let ys: Vec<f64> = xs.iter().map(|p| -60.0 - p[0]).collect();
        let g = Grf::with_samples(h, &xs, &ys).expect("pd");
        let qs: Vec<Point> = (0..300)
            .map(|k| [k as f64 * 0.05, 7.0 + (k % 7) as f64])
            .collect();
        for (q, b) in qs.iter().zip(g.predict_many(&qs)) {
            let a = g.predict(*q);
            assert!(
                (a.mean_dbm - b.mean_dbm).abs() < 1e-9 && (a.var_db2 - b.var_db2).abs() < 1e-9,
                "{a:?} {b:?}"
            );
        }
        assert!(
            Grf::new(h)
                .expect("valid")
                .predict_many(&qs)
                .iter()
                .all(|p| p.var_db2 == h.signal_var())
        );
    }

    #[test]
    fn predictions_fall_back_to_the_prior_far_away() {
        let h = Hyper::default();
        let g = Grf::with_samples(h, &[[0.0, 0.0], [1.0, 0.0]], &[-40.0, -42.0]).expect("pd");
        let far = g.predict([500.0, 500.0]);
        assert!((far.mean_dbm - h.mean_dbm).abs() < 1e-9);
        assert!((far.var_db2 - h.signal_var()).abs() < 1e-9);
        let near = g.predict([0.0, 0.0]);
        assert!(near.var_db2 < h.signal_var() * 0.1);
        assert!((g.predict_mean([0.3, 0.0]) - g.predict([0.3, 0.0]).mean_dbm).abs() < 1e-12);
    }

    #[test]
    fn bad_samples_are_rejected_without_changing_the_field() {
        let mut g = Grf::new(Hyper::default()).expect("valid");
        g.push([0.0, 0.0], -50.0).expect("pd");
        assert!(matches!(
            g.push([f64::NAN, 0.0], -50.0),
            Err(GrfError::InvalidSample { .. })
        ));
        assert!(g.push([1.0, 0.0], f64::INFINITY).is_err());
        assert_eq!(g.len(), 1);
        assert!(
            Grf::new(Hyper {
                sigma_n_db: -1.0,
                ..Hyper::default()
            })
            .is_err()
        );
    }
}
