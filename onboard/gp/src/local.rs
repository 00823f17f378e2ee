//! A local (nearest-neighbour) GP approximation for large training sets.
//!
//! Annex D conditions its random field on the whole visible surface, 5 000 - 21 000 points
//! (§V-B), and the implicit surface on more (the tactile points are added). An exact GP costs
//! O(N³) to factor: at N = 21 000 about 3·10¹² flops and 3.5 GB for the matrix, far past the 1 s
//! an exploration step may spend. Here each query is conditioned only on its k nearest training
//! points (k-d tree), each a k × k Cholesky: O(k³) per query, independent of N.
//!
//! This is an approximation, not eqs. 3-4 on all points: points beyond the k nearest are
//! dropped, so the mean is a local interpolation and the variance is an upper bound on the exact
//! one (conditioning on fewer points never lowers the posterior variance). With the
//! squared-exponential kernel the dropped points' weight decays as exp(−d²/σ_w²), so the error
//! is small when the k nearest points span a few σ_w or when the data are dense and smooth; the
//! test `local_matches_exact_on_smooth_terrain` (tests/local_vs_exact.rs) measures it against
//! [`crate::ExactGp`] on a synthetic 2.5-D terrain of 1 500 points (mean error < 1 mm).
//!
//! `insert` rebuilds the k-d tree over all points rather than extending a mutable one: kiddo's
//! immutable tree takes any number of points on one plane (the tactile grids are planar; its
//! mutable tree panics past its bucket size there), and the rebuild costs 2.5 ms at 34 000
//! points, a tenth of one touch's GPIS update (benches/tactile.rs).

use std::num::NonZero;

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use crate::cholesky::Cholesky;
use crate::{Error, Prediction, SeKernel, check_training};

/// A GP whose every prediction is conditioned on the k nearest training points.
pub struct LocalGp<const D: usize> {
    points: Vec<[f64; D]>,
    /// y − m.
    centred: Vec<f64>,
    tree: ImmutableKdTree<f64, D>,
    kernel: SeKernel,
    prior_mean: f64,
    neighbours: NonZero<usize>,
}

impl<const D: usize> LocalGp<D> {
    /// Conditions on `points` → `values` with the constant prior mean `prior_mean`, `kernel`,
    /// and `neighbours` (k) training points per query.
    pub fn new(
        points: &[[f64; D]],
        values: &[f64],
        prior_mean: f64,
        kernel: SeKernel,
        neighbours: usize,
    ) -> Result<Self, Error> {
        check_training(points, values)?;
        kernel.validate()?;
        if !prior_mean.is_finite() {
            return Err(Error::NotFinite { index: 0 });
        }
        let neighbours = NonZero::new(neighbours).ok_or(Error::ZeroNeighbours)?;
        Ok(Self {
            points: points.to_vec(),
            centred: values.iter().map(|v| v - prior_mean).collect(),
            tree: ImmutableKdTree::new_from_slice(points),
            kernel,
            prior_mean,
            neighbours,
        })
    }

    /// Adds training points (e.g. one touch's tactile points) and rebuilds the k-d tree. On an
    /// error nothing is added.
    pub fn insert(&mut self, points: &[[f64; D]], values: &[f64]) -> Result<(), Error> {
        if points.is_empty() && values.is_empty() {
            return Ok(());
        }
        check_training(points, values)?;
        self.points.extend_from_slice(points);
        self.centred
            .extend(values.iter().map(|v| v - self.prior_mean));
        self.tree = ImmutableKdTree::new_from_slice(&self.points);
        Ok(())
    }

    /// Mean and latent variance at `x` from the k nearest training points (eqs. 3-4 on them).
    pub fn predict(&self, x: &[f64; D]) -> Prediction {
        let near = self.tree.nearest_n::<SquaredEuclidean>(x, self.neighbours);
        let idx: Vec<usize> = near.iter().map(|n| n.item as usize).collect();
        let n = idx.len();
        let noise = self.kernel.noise * self.kernel.noise;
        let mut k = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..=i {
                let c = self.kernel.cov(&self.points[idx[i]], &self.points[idx[j]]);
                k[i * n + j] = c + if i == j { noise } else { 0.0 };
            }
        }
        let Some(chol) = Cholesky::factor(k, n) else {
            // Not reachable with σ_n > 0 and the jitter; the prior is the honest answer.
            return Prediction {
                mean: self.prior_mean,
                var: self.kernel.prior_var(),
            };
        };
        let k_star: Vec<f64> = near
            .iter()
            .map(|nb| self.kernel.cov_sq(nb.distance))
            .collect();
        let mut alpha: Vec<f64> = idx.iter().map(|&i| self.centred[i]).collect();
        chol.solve(&mut alpha);
        let mean = self.prior_mean + k_star.iter().zip(&alpha).map(|(a, b)| a * b).sum::<f64>();
        let mut v = k_star;
        chol.solve_lower(&mut v);
        let var = (self.kernel.prior_var() - v.iter().map(|x| x * x).sum::<f64>()).max(0.0);
        Prediction { mean, var }
    }

    /// Squared distance from `x` to its nearest training point: beyond a few σ_w the training
    /// data weigh exp(−d²/σ_w²) and the prediction is the prior.
    pub fn nearest_sq_dist(&self, x: &[f64; D]) -> f64 {
        self.tree.nearest_one::<SquaredEuclidean>(x).distance
    }

    /// [`Self::predict`] at each point, on all cores.
    pub fn predict_many(&self, xs: &[[f64; D]]) -> Vec<Prediction> {
        xs.par_iter().map(|x| self.predict(x)).collect()
    }

    /// Number of training points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True if it has no training point (never, once built).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The kernel it was built with.
    pub fn kernel(&self) -> &SeKernel {
        &self.kernel
    }

    /// The constant prior mean.
    pub fn prior_mean(&self) -> f64 {
        self.prior_mean
    }

    /// k, the neighbours per query.
    pub fn neighbours(&self) -> usize {
        self.neighbours.get()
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
    fn with_all_points_as_neighbours_it_is_the_exact_gp() {
        let points: Vec<[f64; 1]> = (0..12).map(|i| [i as f64 * 0.13]).collect();
        let values: Vec<f64> = points.iter().map(|p| (3.0 * p[0]).sin()).collect();
        let local = LocalGp::new(&points, &values, 0.2, KERNEL, 12).expect("local");
        let exact = crate::ExactGp::new(&points, &values, 0.2, KERNEL).expect("exact");
        for x in [[0.05], [0.7], [2.0]] {
            let (a, b) = (local.predict(&x), exact.predict(&x));
            assert!(
                (a.mean - b.mean).abs() < 1e-9 && (a.var - b.var).abs() < 1e-9,
                "{a:?} {b:?}"
            );
        }
    }

    #[test]
    fn insert_adds_points_that_change_predictions() {
        let mut gp = LocalGp::new(&[[0.0, 0.0]], &[0.0], 0.0, KERNEL, 8).expect("gp");
        let before = gp.predict(&[1.0, 1.0]);
        gp.insert(&[[1.0, 1.0]], &[3.0]).expect("insert");
        let after = gp.predict(&[1.0, 1.0]);
        assert_eq!(gp.len(), 2);
        assert!(
            before.mean.abs() < 0.1 && (after.mean - 3.0).abs() < 0.01,
            "{before:?} {after:?}"
        );
        assert!(after.var < before.var * 0.01);
        assert!(matches!(
            gp.insert(&[[f64::NAN, 0.0]], &[1.0]),
            Err(Error::NotFinite { .. })
        ));
        assert_eq!(gp.len(), 2);
    }

    #[test]
    fn rejects_zero_neighbours() {
        assert_eq!(
            LocalGp::new(&[[0.0]], &[0.0], 0.0, KERNEL, 0).err(),
            Some(Error::ZeroNeighbours)
        );
    }
}
