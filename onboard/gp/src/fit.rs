//! Hyperparameters (σ_c, σ_w, σ_n of eqs. 1 and 5) by maximising the log marginal likelihood.
//!
//! Annex D chose them "empirically" on a 1 m³ area (§III-B); here they are learned from the
//! data themselves: a seeded random subsample of at most [`MAX_FIT_POINTS`] points (an exact
//! GP's O(n³) per evaluation), a constant prior mean at the subsample's median, and Nelder-Mead
//! on the logs of the three hyperparameters, each clamped to bounds derived from the data (so a
//! flat, noise-only set cannot run the length scale off to infinity).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::kernel::SeKernel;
use crate::{Error, check_training};

/// Most points the likelihood is evaluated on.
///
/// 300: the exact GP's Cholesky per evaluation costs ~3 ms there, and a fit takes ~100
/// evaluations, a few hundred ms of an exploration step's second.
pub const MAX_FIT_POINTS: usize = 300;
/// The fit stops when the simplex's likelihoods are this close, nats: hyperparameters that
/// close in likelihood are equally good.
const LIKELIHOOD_TOLERANCE: f64 = 1e-3;

/// Fewest points a fit accepts.
pub const MIN_FIT_POINTS: usize = 8;

/// Learns σ_c, σ_w and σ_n from `points` → `values`, starting from `initial`; `seed` draws the
/// subsample. Bounds: σ_w in [extent/1000, 2·extent], σ_c in [std/100, 10·std], σ_n in
/// [std/10⁴, 2·std], with extent the bounding box's diagonal and std the values' spread.
pub fn fit_kernel<const D: usize>(
    points: &[[f64; D]],
    values: &[f64],
    initial: SeKernel,
    seed: u64,
) -> Result<SeKernel, Error> {
    fit_kernel_within(points, values, initial, seed, &FitBounds::default())
}

/// The caller's bounds on the hyperparameters; each given pair (min, max) replaces the one
/// derived from the data (see [`fit_kernel`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FitBounds {
    /// σ_c's bounds, in the values' unit.
    pub sigma_c: Option<(f64, f64)>,
    /// σ_w's bounds, m.
    pub length_m: Option<(f64, f64)>,
    /// σ_n's bounds, in the values' unit.
    pub noise: Option<(f64, f64)>,
}

/// [`fit_kernel`] within the caller's physical limits, e.g. a terrain model whose prior must
/// allow centimetres of relief in a gap even if the visible surface is flat to the noise.
pub fn fit_kernel_within<const D: usize>(
    points: &[[f64; D]],
    values: &[f64],
    initial: SeKernel,
    seed: u64,
    given: &FitBounds,
) -> Result<SeKernel, Error> {
    for (name, b) in [
        ("sigma_c bounds", given.sigma_c),
        ("length bounds", given.length_m),
        ("noise bounds", given.noise),
    ] {
        if let Some((lo, hi)) = b
            && !(lo > 0.0 && hi >= lo && hi.is_finite())
        {
            return Err(Error::BadKernel { name, value: lo });
        }
    }
    check_training(points, values)?;
    initial.validate()?;
    if points.len() < MIN_FIT_POINTS {
        return Err(Error::TooFewPoints {
            got: points.len(),
            need: MIN_FIT_POINTS,
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let chosen: Vec<usize> = if points.len() > MAX_FIT_POINTS {
        subsample(&mut rng, points.len(), MAX_FIT_POINTS)
    } else {
        (0..points.len()).collect()
    };
    let xs: Vec<[f64; D]> = chosen.iter().map(|&i| points[i]).collect();
    let ys: Vec<f64> = chosen.iter().map(|&i| values[i]).collect();
    let mean = median(&ys);
    let centred: Vec<f64> = ys.iter().map(|y| y - mean).collect();

    let mut bounds = Bounds::from_data(&xs, &centred);
    for (i, b) in [given.sigma_c, given.length_m, given.noise]
        .into_iter()
        .enumerate()
    {
        if let Some((lo, hi)) = b {
            bounds.lo[i] = lo.ln();
            bounds.hi[i] = hi.ln();
        }
    }
    // Squared distances once: an evaluation is then exps and a Cholesky.
    let n = xs.len();
    let d2: Vec<f64> = (0..n * n)
        .map(|ij| crate::kernel::sq_dist(&xs[ij / n], &xs[ij % n]))
        .collect();
    let objective = |theta: &[f64; 3]| -> f64 {
        let k = bounds.kernel(theta);
        neg_log_likelihood(&d2, &centred, &k).unwrap_or(f64::INFINITY)
    };
    let start = bounds.clamp([
        initial.sigma_c.ln(),
        initial.length_m.ln(),
        initial.noise.max(1e-300).ln(),
    ]);
    // Two rounds: the second restarts the simplex at the first's best (Nelder-Mead can stall).
    let first = nelder_mead(&objective, start, 1.0, 300, LIKELIHOOD_TOLERANCE);
    let best = nelder_mead(&objective, first, 0.3, 80, LIKELIHOOD_TOLERANCE);
    Ok(bounds.kernel(&best))
}

/// `m` distinct indices in 0..n, uniformly (a partial Fisher-Yates shuffle).
pub(crate) fn subsample(rng: &mut impl Rng, n: usize, m: usize) -> Vec<usize> {
    let mut all: Vec<usize> = (0..n).collect();
    let m = m.min(n);
    for i in 0..m {
        let j = rng.random_range(i..n);
        all.swap(i, j);
    }
    all.truncate(m);
    all
}

/// −log p(y | X) for zero-mean `y`, from the points' squared distances `d2` (n × n).
fn neg_log_likelihood(d2: &[f64], y: &[f64], k: &SeKernel) -> Option<f64> {
    let n = y.len();
    let noise = k.noise * k.noise;
    let mut jitter = 0.0;
    let mut chol = None;
    for _ in 0..4 {
        let m = nalgebra::DMatrix::from_fn(n, n, |i, j| {
            k.cov_sq(d2[i * n + j]) + if i == j { noise + jitter } else { 0.0 }
        });
        chol = m.cholesky();
        if chol.is_some() {
            break;
        }
        jitter = if jitter == 0.0 {
            1e-10 * k.prior_var()
        } else {
            jitter * 100.0
        };
    }
    let chol = chol?;
    let y = nalgebra::DVector::from_column_slice(y);
    let alpha = chol.solve(&y);
    let log_det: f64 = chol.l_dirty().diagonal().iter().map(|d| 2.0 * d.ln()).sum();
    let v = 0.5 * y.dot(&alpha)
        + 0.5 * log_det
        + 0.5 * y.len() as f64 * (2.0 * std::f64::consts::PI).ln();
    v.is_finite().then_some(v)
}

/// Median (the mean of the two middle values for an even count).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return 0.0;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Log-space bounds of (σ_c, σ_w, σ_n).
struct Bounds {
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Bounds {
    fn from_data<const D: usize>(xs: &[[f64; D]], centred: &[f64]) -> Self {
        let mut extent2 = 0.0;
        for d in 0..D {
            let (lo, hi) = xs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p[d]), hi.max(p[d]))
                });
            extent2 += (hi - lo) * (hi - lo);
        }
        let extent = extent2.sqrt().max(1e-6);
        let var = centred.iter().map(|y| y * y).sum::<f64>() / centred.len() as f64;
        let std = var.sqrt().max(1e-6);
        Self {
            lo: [(std / 100.0).ln(), (extent / 1000.0).ln(), (std / 1e4).ln()],
            hi: [(std * 10.0).ln(), (extent * 2.0).ln(), (std * 2.0).ln()],
        }
    }

    fn clamp(&self, theta: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|i| theta[i].clamp(self.lo[i], self.hi[i]))
    }

    fn kernel(&self, theta: &[f64; 3]) -> SeKernel {
        let t = self.clamp(*theta);
        SeKernel {
            sigma_c: t[0].exp(),
            length_m: t[1].exp(),
            noise: t[2].exp(),
        }
    }
}

/// Nelder-Mead minimisation of `f` from `start` (initial simplex steps `step`), at most
/// `max_evals` evaluations or until its values are within `f_tol`; returns the best vertex.
fn nelder_mead(
    f: &impl Fn(&[f64; 3]) -> f64,
    start: [f64; 3],
    step: f64,
    max_evals: usize,
    f_tol: f64,
) -> [f64; 3] {
    let mut simplex: Vec<([f64; 3], f64)> = (0..4)
        .map(|i| {
            let mut x = start;
            if i > 0 {
                x[i - 1] += step;
            }
            (x, f(&x))
        })
        .collect();
    let mut evals = 4;
    let lerp = |a: &[f64; 3], b: &[f64; 3], t: f64| -> [f64; 3] {
        std::array::from_fn(|i| a[i] + t * (b[i] - a[i]))
    };
    while evals < max_evals {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        if (simplex[3].1 - simplex[0].1).abs() < f_tol {
            break;
        }
        let centroid: [f64; 3] =
            std::array::from_fn(|i| simplex[..3].iter().map(|v| v.0[i]).sum::<f64>() / 3.0);
        let worst = simplex[3];
        let reflected = lerp(&centroid, &worst.0, -1.0);
        let fr = f(&reflected);
        evals += 1;
        if fr < simplex[0].1 {
            let expanded = lerp(&centroid, &worst.0, -2.0);
            let fe = f(&expanded);
            evals += 1;
            simplex[3] = if fe < fr {
                (expanded, fe)
            } else {
                (reflected, fr)
            };
        } else if fr < simplex[2].1 {
            simplex[3] = (reflected, fr);
        } else {
            let contracted = if fr < worst.1 {
                lerp(&centroid, &reflected, 0.5)
            } else {
                lerp(&centroid, &worst.0, 0.5)
            };
            let fc = f(&contracted);
            evals += 1;
            if fc < worst.1.min(fr) {
                simplex[3] = (contracted, fc);
            } else {
                // Shrink towards the best vertex.
                let best = simplex[0].0;
                for v in simplex.iter_mut().skip(1) {
                    v.0 = lerp(&best, &v.0, 0.5);
                    v.1 = f(&v.0);
                }
                evals += 3;
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex[0].0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nelder_mead_finds_a_quadratic_minimum() {
        let f = |x: &[f64; 3]| {
            (x[0] - 1.0).powi(2) + 2.0 * (x[1] + 0.5).powi(2) + (x[2] - 0.25).powi(2)
        };
        let m = nelder_mead(&f, [0.0; 3], 1.0, 600, 1e-12);
        assert!(
            (m[0] - 1.0).abs() < 1e-3 && (m[1] + 0.5).abs() < 1e-3 && (m[2] - 0.25).abs() < 1e-3,
            "{m:?}"
        );
    }

    #[test]
    fn median_of_odd_and_even_sets() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    }

    #[test]
    fn rejects_too_few_points() {
        let k = SeKernel {
            sigma_c: 1.0,
            length_m: 1.0,
            noise: 0.1,
        };
        assert!(matches!(
            fit_kernel(&[[0.0], [1.0]], &[0.0, 1.0], k, 1),
            Err(Error::TooFewPoints { got: 2, .. })
        ));
    }
}
