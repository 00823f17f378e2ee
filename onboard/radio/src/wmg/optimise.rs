//! Maximum-marginal-likelihood hyperparameters (annex B §III-B): L-BFGS on the analytic
//! gradient, box bounds by a logistic change of variables, and seeded restarts.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::geom::Point;
use crate::wmg::hyper::Hyper;
use crate::wmg::likelihood::{N_PARAMS, from_theta, lml_and_gradient, to_theta};

/// Box bounds on the hyperparameters searched by [`optimise`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HyperBounds {
    /// C may leave the range of the data by this much, dB.
    pub mean_margin_db: f64,
    /// [min, max] of σ_c, dB.
    pub sigma_c_db: [f64; 2],
    /// [min, max] of σ_w, m.
    pub sigma_w_m: [f64; 2],
    /// [min, max] of σ_n, dB.
    pub sigma_n_db: [f64; 2],
}

impl Default for HyperBounds {
    /// Ranges we chose for indoor/outdoor WiFi: RSS spans at most ~60 dB, structure is between a
    /// wall's width and a site's size, and adapters report whole dB (σ_n ≥ 0.1 keeps K well
    /// conditioned).
    fn default() -> Self {
        Self {
            mean_margin_db: 30.0,
            sigma_c_db: [0.3, 60.0],
            sigma_w_m: [0.3, 200.0],
            sigma_n_db: [0.1, 20.0],
        }
    }
}

/// How [`optimise`] searches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OptimiserConfig {
    /// L-BFGS iterations per start.
    pub max_iterations: usize,
    /// Starts in addition to the given one: the first is a guess from the data, the others are
    /// random (0: warm start only).
    pub restarts: usize,
    /// Seed of the random starts.
    pub seed: u64,
    /// Also fit σ_n. The reference fits [C, σ_c, σ_w] only; logs from unknown adapters need σ_n
    /// too, so it is on by default.
    pub optimise_noise: bool,
    /// Stop when the largest gradient component (in the search variables) falls below this.
    pub gradient_tolerance: f64,
    /// Search bounds.
    pub bounds: HyperBounds,
}

impl Default for OptimiserConfig {
    /// 50 iterations and 2 restarts (3 starts): we measured convergence in 15-40 iterations on
    /// synthetic fields, and restarts guard against the short-length-scale local optimum.
    fn default() -> Self {
        Self {
            max_iterations: 50,
            restarts: 2,
            seed: 0x5eed,
            optimise_noise: true,
            gradient_tolerance: 1e-5,
            bounds: HyperBounds::default(),
        }
    }
}

/// What [`optimise`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimiseReport {
    /// The best hyperparameters.
    pub hyper: Hyper,
    /// log marginal likelihood at `hyper`.
    pub lml: f64,
    /// log marginal likelihood at the given start (clamped into the bounds).
    pub lml_start: f64,
    /// Likelihood evaluations used, all starts together.
    pub evaluations: usize,
    /// Starts that produced a finite likelihood.
    pub starts: usize,
}

/// Why [`optimise`] could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OptimiseError {
    /// Fewer than three samples carry no information on three scales.
    #[error("hyperparameter optimisation needs at least 3 samples, got {0}")]
    TooFewSamples(usize),
    /// Samples contained non-finite values.
    #[error("hyperparameter optimisation: sample {0} is not finite")]
    BadSample(usize),
    /// No start gave a finite likelihood.
    #[error("hyperparameter optimisation: the likelihood was not finite at any of {0} starts")]
    NoFiniteStart(usize),
}

/// Maps search variables u ∈ ℝᵏ to θ inside the box, and back.
struct Transform {
    lo: [f64; N_PARAMS],
    hi: [f64; N_PARAMS],
    free: Vec<usize>,
    fixed: [f64; N_PARAMS],
}

fn sigmoid(u: f64) -> f64 {
    1.0 / (1.0 + (-u).exp())
}

impl Transform {
    fn theta(&self, u: &[f64]) -> [f64; N_PARAMS] {
        let mut t = self.fixed;
        for (k, &i) in self.free.iter().enumerate() {
            t[i] = self.lo[i] + (self.hi[i] - self.lo[i]) * sigmoid(u[k]);
        }
        t
    }

    fn u(&self, theta: &[f64; N_PARAMS]) -> Vec<f64> {
        self.free
            .iter()
            .map(|&i| {
                let f =
                    ((theta[i] - self.lo[i]) / (self.hi[i] - self.lo[i])).clamp(1e-6, 1.0 - 1e-6);
                (f / (1.0 - f)).ln()
            })
            .collect()
    }

    /// f(u) = -lml and ∂f/∂u.
    fn eval(&self, xs: &[Point], ys: &[f64], u: &[f64]) -> Option<(f64, Vec<f64>)> {
        let t = self.theta(u);
        let (lml, g) = lml_and_gradient(xs, ys, &from_theta(&t)).ok()?;
        if !lml.is_finite() || g.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let grad = self
            .free
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                let s = sigmoid(u[k]);
                -g[i] * (self.hi[i] - self.lo[i]) * s * (1.0 - s)
            })
            .collect();
        Some((-lml, grad))
    }
}

/// Maximises the log marginal likelihood of `ys` at `xs` over the hyperparameters, starting from
/// `start` (its σ_n is kept when `optimise_noise` is off).
pub fn optimise(
    xs: &[Point],
    ys: &[f64],
    start: &Hyper,
    cfg: &OptimiserConfig,
) -> Result<OptimiseReport, OptimiseError> {
    let n = xs.len().min(ys.len());
    if n < 3 {
        return Err(OptimiseError::TooFewSamples(n));
    }
    if let Some(i) =
        (0..n).find(|&i| !(xs[i][0].is_finite() && xs[i][1].is_finite() && ys[i].is_finite()))
    {
        return Err(OptimiseError::BadSample(i));
    }
    let (xs, ys) = (&xs[..n], &ys[..n]);
    let ymin = ys.iter().copied().fold(f64::INFINITY, f64::min);
    let ymax = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let b = &cfg.bounds;
    let lo = [
        ymin - b.mean_margin_db,
        b.sigma_c_db[0].ln(),
        b.sigma_w_m[0].ln(),
        b.sigma_n_db[0].ln(),
    ];
    let hi = [
        ymax + b.mean_margin_db,
        b.sigma_c_db[1].ln(),
        b.sigma_w_m[1].ln(),
        b.sigma_n_db[1].ln(),
    ];
    let free: Vec<usize> = if cfg.optimise_noise {
        vec![0, 1, 2, 3]
    } else {
        vec![0, 1, 2]
    };
    let tr = Transform {
        lo,
        hi,
        free,
        fixed: to_theta(start),
    };

    let mut starts = vec![tr.u(&to_theta(start))];
    if cfg.restarts > 0 {
        starts.push(tr.u(&to_theta(&data_guess(xs, ys, start))));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    for _ in 1..cfg.restarts {
        // Uniform in u ∈ [-2.5, 2.5]: the middle 85 % of each bounded range.
        starts.push(
            tr.free
                .iter()
                .map(|_| rng.random::<f64>() * 5.0 - 2.5)
                .collect(),
        );
    }

    let mut evaluations = 0;
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut lml_start = f64::NEG_INFINITY;
    let mut finite_starts = 0;
    for (k, u0) in starts.iter().enumerate() {
        let Some((f, u)) = lbfgs(&tr, xs, ys, u0.clone(), cfg, &mut evaluations, |f0| {
            if k == 0 {
                lml_start = -f0;
            }
        }) else {
            continue;
        };
        finite_starts += 1;
        if best.as_ref().is_none_or(|(bf, _)| f < *bf) {
            best = Some((f, u));
        }
    }
    let (f, u) = best.ok_or(OptimiseError::NoFiniteStart(starts.len()))?;
    Ok(OptimiseReport {
        hyper: from_theta(&tr.theta(&u)),
        lml: -f,
        lml_start,
        evaluations,
        starts: finite_starts,
    })
}

/// A start from the data: C = mean, σ_c = spread, σ_w = a quarter of the extent, σ_n = spread/5
/// (our rule of thumb; the search moves away from it quickly).
fn data_guess(xs: &[Point], ys: &[f64], start: &Hyper) -> Hyper {
    let n = ys.len() as f64;
    let mean = ys.iter().sum::<f64>() / n;
    let sd = (ys.iter().map(|y| (y - mean).powi(2)).sum::<f64>() / n)
        .sqrt()
        .max(0.5);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in xs {
        for a in 0..2 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1.0);
    Hyper {
        mean_dbm: mean,
        sigma_c_db: sd,
        sigma_w_m: extent / 4.0,
        sigma_n_db: (sd / 5.0).max(start.sigma_n_db.min(sd)),
    }
}

/// History kept by L-BFGS; 6 pairs is plenty for 3-4 variables.
const MEMORY: usize = 6;

/// Minimises f from `u`; returns (f, u) at the end, or None when f is not finite at `u`.
fn lbfgs(
    tr: &Transform,
    xs: &[Point],
    ys: &[f64],
    mut u: Vec<f64>,
    cfg: &OptimiserConfig,
    evaluations: &mut usize,
    mut on_start: impl FnMut(f64),
) -> Option<(f64, Vec<f64>)> {
    *evaluations += 1;
    let (mut f, mut g) = tr.eval(xs, ys, &u)?;
    on_start(f);
    let mut mem: Vec<(Vec<f64>, Vec<f64>, f64)> = Vec::new();
    for _ in 0..cfg.max_iterations {
        if g.iter().fold(0.0f64, |m, v| m.max(v.abs())) < cfg.gradient_tolerance {
            break;
        }
        let mut d = two_loop(&g, &mem);
        let mut slope: f64 = d.iter().zip(&g).map(|(a, b)| a * b).sum();
        if slope >= 0.0 || !slope.is_finite() {
            mem.clear();
            d = g.iter().map(|v| -v).collect();
            slope = -g.iter().map(|v| v * v).sum::<f64>();
        }
        // First step without curvature information: at most one unit in u.
        let mut t = if mem.is_empty() {
            1.0 / d.iter().fold(1.0f64, |m, v| m.max(v.abs()))
        } else {
            1.0
        };
        let mut accepted = None;
        for _ in 0..30 {
            let trial: Vec<f64> = u.iter().zip(&d).map(|(a, b)| a + t * b).collect();
            *evaluations += 1;
            if let Some((ft, gt)) = tr.eval(xs, ys, &trial)
                && ft <= f + 1e-4 * t * slope
            {
                accepted = Some((trial, ft, gt));
                break;
            }
            t *= 0.5;
        }
        let Some((un, fnew, gn)) = accepted else {
            if mem.is_empty() {
                break;
            }
            mem.clear();
            continue;
        };
        let s: Vec<f64> = un.iter().zip(&u).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = gn.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy: f64 = s.iter().zip(&y).map(|(a, b)| a * b).sum();
        if sy > 1e-12 {
            if mem.len() == MEMORY {
                mem.remove(0);
            }
            mem.push((s, y, 1.0 / sy));
        }
        let done = (f - fnew).abs() <= 1e-10 * (1.0 + f.abs());
        u = un;
        f = fnew;
        g = gn;
        if done {
            break;
        }
    }
    Some((f, u))
}

/// d = -H·g by the L-BFGS two-loop recursion.
fn two_loop(g: &[f64], mem: &[(Vec<f64>, Vec<f64>, f64)]) -> Vec<f64> {
    let mut q = g.to_vec();
    let mut a = vec![0.0; mem.len()];
    for (k, (s, y, rho)) in mem.iter().enumerate().rev() {
        a[k] = rho * s.iter().zip(&q).map(|(x, z)| x * z).sum::<f64>();
        for (qi, yi) in q.iter_mut().zip(y) {
            *qi -= a[k] * yi;
        }
    }
    if let Some((s, y, _)) = mem.last() {
        let gamma =
            s.iter().zip(y).map(|(a, b)| a * b).sum::<f64>() / y.iter().map(|v| v * v).sum::<f64>();
        q.iter_mut().for_each(|v| *v *= gamma);
    }
    for (k, (s, y, rho)) in mem.iter().enumerate() {
        let beta = rho * y.iter().zip(&q).map(|(x, z)| x * z).sum::<f64>();
        for (qi, si) in q.iter_mut().zip(s) {
            *qi += (a[k] - beta) * si;
        }
    }
    q.iter().map(|v| -v).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::radio_model::standard_normal;
    use crate::wmg::cholesky::PackedCholesky;

    /// Draws y ~ GRF(truth) at n random points of a `side` m square.
    fn sample_grf(truth: &Hyper, n: usize, side: f64, seed: u64) -> (Vec<Point>, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let xs: Vec<Point> = (0..n)
            .map(|_| [rng.random::<f64>() * side, rng.random::<f64>() * side])
            .collect();
        // Tiny jitter only for the draw of the latent field.
        let l = PackedCholesky::factor(n, |i, j| {
            truth.kernel(xs[i], xs[j]) + if i == j { 1e-8 } else { 0.0 }
        })
        .expect("kernel matrix with jitter is positive definite");
        let z: Vec<f64> = (0..n).map(|_| standard_normal(&mut rng)).collect();
        let ys = (0..n)
            .map(|i| {
                let f: f64 = l.row(i).iter().zip(&z).map(|(a, b)| a * b).sum();
                truth.mean_dbm + f + truth.sigma_n_db * standard_normal(&mut rng)
            })
            .collect();
        (xs, ys)
    }

    #[test]
    fn lands_near_the_true_hyperparameters() {
        let truth = Hyper {
            mean_dbm: -65.0,
            sigma_c_db: 6.0,
            sigma_w_m: 4.0,
            sigma_n_db: 1.0,
        };
        let (xs, ys) = sample_grf(&truth, 220, 30.0, 21);
        let start = Hyper {
            mean_dbm: -50.0,
            sigma_c_db: 20.0,
            sigma_w_m: 15.0,
            sigma_n_db: 4.0,
        };
        let r = optimise(&xs, &ys, &start, &OptimiserConfig::default()).expect("optimises");
        let (lml_truth, _) = lml_and_gradient(&xs, &ys, &truth).expect("pd");
        assert!(
            r.lml > r.lml_start + 10.0,
            "likelihood must increase: {} -> {}",
            r.lml_start,
            r.lml
        );
        // The maximum is at least as likely as the truth that generated the data.
        assert!(r.lml >= lml_truth - 1e-6, "{} < truth {lml_truth}", r.lml);
        let h = r.hyper;
        assert!((h.mean_dbm - truth.mean_dbm).abs() < 4.0, "{h:?}");
        assert!((h.sigma_c_db / truth.sigma_c_db - 1.0).abs() < 0.4, "{h:?}");
        assert!((h.sigma_w_m / truth.sigma_w_m - 1.0).abs() < 0.2, "{h:?}");
        assert!(
            (h.sigma_n_db / truth.sigma_n_db - 1.0).abs() < 0.25,
            "{h:?}"
        );
    }

    #[test]
    fn fixed_noise_is_kept_and_bounds_hold() {
        let truth = Hyper {
            mean_dbm: -70.0,
            sigma_c_db: 5.0,
            sigma_w_m: 3.0,
            sigma_n_db: 1.5,
        };
        let (xs, ys) = sample_grf(&truth, 80, 20.0, 4);
        let cfg = OptimiserConfig {
            optimise_noise: false,
            bounds: HyperBounds {
                sigma_w_m: [0.5, 2.0],
                ..HyperBounds::default()
            },
            ..OptimiserConfig::default()
        };
        let r = optimise(&xs, &ys, &truth, &cfg).expect("optimises");
        assert_eq!(r.hyper.sigma_n_db, truth.sigma_n_db);
        assert!(r.hyper.sigma_w_m <= 2.0 + 1e-9 && r.hyper.sigma_w_m >= 0.5 - 1e-9);
    }

    #[test]
    fn too_few_or_bad_samples_are_errors() {
        let h = Hyper::default();
        let cfg = OptimiserConfig::default();
        assert_eq!(
            optimise(&[[0.0, 0.0]], &[-50.0], &h, &cfg),
            Err(OptimiseError::TooFewSamples(1))
        );
        let xs = [[0.0, 0.0], [1.0, 0.0], [f64::NAN, 0.0]];
        assert_eq!(
            optimise(&xs, &[-50.0, -51.0, -52.0], &h, &cfg),
            Err(OptimiseError::BadSample(2))
        );
    }
}
