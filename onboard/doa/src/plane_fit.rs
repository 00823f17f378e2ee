//! The regularised plane fit behind [`crate::world_fit`]: bearing search, censored samples, Gamma GLM.
//!
//! Model, about the robot centre, for sample `k` of adapter `j` at offset `d_k`, boresight `psi_k`:
//! `r_k = c + g . d_k + G_j(phi - psi_k) + e_k`. For a bearing `phi` the gain is known and the
//! rest is linear in `theta = (c, g)`; the prior of [`Prior`] regularises `g`. Three steps:
//!
//! 1. least squares in dB over the heard samples for every trial bearing ([`solve_bearing`]);
//! 2. samples an adapter did not hear (below its sensitivity) are censored observations: each
//!    takes its conditional mean below the sensitivity under the current fit (an EM step of the
//!    Tobit model), so that hearing only the lucky upward fades of a weak antenna does not bias `g`;
//! 3. Nakagami fading makes the received power Gamma distributed about the local mean, so the
//!    maximum-likelihood fit is a Gamma GLM with a log link (McCullagh and Nelder, ch. 8); its IRLS
//!    step is a least-squares solve on the working response
//!    `z = eta + (10 / ln 10) (10^((r - eta) / 10) - 1)`, with unit weights whatever m is.
//!    Deep fades then pull by at most 4.3 dB instead of their full depth.

use hal::wifi::MAX_ADAPTERS;
use nalgebra::{Matrix3, Vector3};

use crate::config::WorldFitConfig;
use crate::path_loss::PathLoss;
use crate::pattern::GainTable;

/// dB per neper of power, 10 / ln 10.
const DB_PER_NEPER: f64 = 10.0 / core::f64::consts::LN_10;
/// Largest residual the GLM step takes at face value, dB. Our choice: a Rayleigh fade 12 dB above
/// the mean has probability e^-16; anything beyond is a glitch and is clipped.
const MAX_GLM_RESIDUAL_DB: f64 = 12.0;

/// A sample relative to the robot centre, compacted for the inner loops.
#[derive(Debug, Clone, Copy, Default)]
pub struct Rel {
    /// Offset from the robot centre, odometry frame, m.
    pub dx: f64,
    /// Offset from the robot centre, odometry frame, m.
    pub dy: f64,
    /// Antenna boresight, odometry frame, rad.
    pub boresight: f64,
    /// Measured RSS, or the sensitivity for a censored sample, dBm.
    pub rss: f64,
    /// Weight (by travel since the sample).
    pub w: f64,
    /// Adapter index.
    pub adapter: u8,
    /// True when the adapter heard nothing: the RSS was below `rss`.
    pub censored: bool,
    /// Gain-compensated value (observed, or imputed when censored), dB.
    pub data: f64,
    /// Working response of the current solve, dB.
    pub y: f64,
}

/// The prior on the gradient `g` for arrival bearing `phi` (unit vector `u`, `n` across it).
///
/// Annex B eq. 1 makes the path-loss part of the gradient point along `u` with magnitude
/// `m = 10 eta / (d ln 10)`; shadowing adds a random part of spread `s` in every direction. With
/// `d` read from the local mean through the nominal log-distance model (the model-based prior of
/// annex B eq. 5, the bearing standing in for the unknown source position),
/// `g ~ N(m u, s^2 I + (r m)^2 u u^T)`, `r` the relative spread of `m`. Without the magnitude prior
/// the part along `u` is free and only the part across is held.
#[derive(Debug, Clone, Copy)]
pub struct Prior {
    /// Per-sample noise variance the prior is weighed against, dB^2.
    pub noise_var: f64,
    cross_var: f64,
    along_rel_var: f64,
    magnitude_on: bool,
    rss_1m_dbm: f64,
    eta: f64,
    located: Option<f64>,
    /// Until the path loss is learned: the magnitude the recent fits found, and its relative spread.
    empirical: Option<(f64, f64)>,
}

impl Prior {
    /// The prior of `cfg` against per-sample noise variance `noise_var` for a fit about `centre`
    /// (odometry frame); `learned` is the online path-loss model when `cfg.learn_path_loss`: its
    /// located AP gives the distance, its exponent the slope (without one yet, no magnitude prior).
    pub fn new(
        cfg: &WorldFitConfig,
        noise_var: f64,
        learned: Option<PathLoss>,
        centre: [f64; 2],
    ) -> Self {
        Self::with_fallback(cfg, noise_var, learned, centre, None)
    }

    /// [`Prior::new`], with `empirical` (magnitude, relative spread) standing in for the path-loss
    /// model while `cfg.learn_path_loss` has none yet.
    pub fn with_fallback(
        cfg: &WorldFitConfig,
        noise_var: f64,
        learned: Option<PathLoss>,
        centre: [f64; 2],
        empirical: Option<(f64, f64)>,
    ) -> Self {
        let s = cfg.cross_gradient_std_db_per_m;
        let (magnitude_on, rss_1m_dbm, eta, located) = if cfg.learn_path_loss {
            match learned {
                Some(m) => {
                    let d = libm::hypot(centre[0] - m.ap_m[0], centre[1] - m.ap_m[1]);
                    let located = (!cfg.path_loss.distance_from_level).then_some(d.max(0.5));
                    (cfg.magnitude_prior, m.rss_1m_dbm, m.eta, located)
                }
                None => (
                    cfg.magnitude_prior && empirical.is_some(),
                    f64::NAN,
                    f64::NAN,
                    None,
                ),
            }
        } else {
            (
                cfg.magnitude_prior,
                cfg.prior_rss_1m_dbm,
                cfg.prior_path_loss_exponent,
                None,
            )
        };
        let empirical = empirical.filter(|_| cfg.learn_path_loss && learned.is_none());
        let rel = empirical.map_or(cfg.magnitude_rel_std, |(_, r)| r.max(cfg.magnitude_rel_std));
        Self {
            noise_var,
            cross_var: s * s,
            along_rel_var: rel * rel,
            magnitude_on,
            rss_1m_dbm,
            eta,
            located,
            empirical,
        }
    }

    /// The distance to the AP, m: the located AP's when learned, else the distance at which the
    /// nominal model gives a local mean of `rss_dbm` (annex B eq. 1 solved for d); closer than
    /// 0.5 m (our choice) the model is not trusted.
    pub fn distance_m(&self, rss_dbm: f64) -> f64 {
        if let Some(d) = self.located {
            return d;
        }
        let d = libm::pow(10.0, (self.rss_1m_dbm - rss_dbm) / (10.0 * self.eta));
        // NaN (no model yet) or overflow: no distance the prior could use.
        if d.is_finite() {
            d.max(0.5)
        } else {
            f64::INFINITY
        }
    }

    /// The prior magnitude along the bearing for a local mean of `rss_dbm` (0 when off).
    fn magnitude(&self, rss_dbm: f64) -> f64 {
        if !self.magnitude_on || !rss_dbm.is_finite() {
            return 0.0;
        }
        if let Some((m, _)) = self.empirical {
            return m;
        }
        10.0 * self.eta / (self.distance_m(rss_dbm) * core::f64::consts::LN_10)
    }
}

/// The solution for one bearing.
#[derive(Debug, Clone, Copy)]
pub struct Solved {
    /// Residual sum of squares plus the prior's penalty.
    pub cost: f64,
    /// (c, g_x, g_y).
    pub theta: Vector3<f64>,
    /// Inverse of the regularised normal matrix.
    pub inv: Matrix3<f64>,
}

impl Solved {
    /// A solution worse than any other.
    pub fn worst() -> Self {
        Self {
            cost: f64::INFINITY,
            theta: Vector3::zeros(),
            inv: Matrix3::zeros(),
        }
    }

    /// The plane's value at `r`'s offset (gain-compensated), dB.
    pub fn predict(&self, r: &Rel) -> f64 {
        self.theta[0] + self.theta[1] * r.dx + self.theta[2] * r.dy
    }
}

/// The normal matrix `sum w h h^T` of the plane, `h = (1, dx, dy)`; with `censored` false the
/// censored samples are left out.
pub fn normal_matrix(rels: &[Rel], censored: bool) -> Matrix3<f64> {
    let (mut s, mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for r in rels.iter().filter(|r| censored || !r.censored) {
        s += r.w;
        sx += r.w * r.dx;
        sy += r.w * r.dy;
        sxx += r.w * r.dx * r.dx;
        sxy += r.w * r.dx * r.dy;
        syy += r.w * r.dy * r.dy;
    }
    Matrix3::new(s, sx, sy, sx, sxx, sxy, sy, sxy, syy)
}

/// Solves `(A0 + v P^-1) theta = b + v P^-1 mu` given the sums `b = (b0, bx, by)` and `q = sum w e^2`.
fn finish(a0: &Matrix3<f64>, b: Vector3<f64>, mut q: f64, phi: f64, prior: &Prior) -> Solved {
    let (s, c) = libm::sincos(phi);
    let along = Vector3::new(0.0, c, s);
    let across = Vector3::new(0.0, -s, c);
    // The mean compensated RSS stands for the local mean when the prior reads a distance from it.
    let m = prior.magnitude(b[0] / a0[(0, 0)]);
    let inv_along = if prior.magnitude_on {
        1.0 / (prior.cross_var + prior.along_rel_var * m * m)
    } else {
        0.0
    };
    let v = prior.noise_var;
    let a = a0
        + across * across.transpose() * (v / prior.cross_var)
        + along * along.transpose() * (v * inv_along);
    let b = b + along * (v * inv_along * m);
    q += v * inv_along * m * m;
    let Some(chol) = a.cholesky() else {
        return Solved::worst();
    };
    let theta = chol.solve(&b);
    Solved {
        cost: q - theta.dot(&b),
        theta,
        inv: chol.inverse(),
    }
}

/// Step 1: least squares in dB over the heard samples for bearing `phi`; `a0` is
/// [`normal_matrix`]`(rels, false)`.
pub fn solve_bearing(
    rels: &[Rel],
    tables: &[GainTable; MAX_ADAPTERS],
    phi: f64,
    prior: &Prior,
    a0: &Matrix3<f64>,
) -> Solved {
    let (mut b0, mut bx, mut by, mut q) = (0.0, 0.0, 0.0, 0.0);
    for r in rels.iter().filter(|r| !r.censored) {
        let e = r.rss - tables[usize::from(r.adapter)].gain_db(phi - r.boresight);
        let we = r.w * e;
        b0 += we;
        bx += we * r.dx;
        by += we * r.dy;
        q += we * e;
    }
    finish(a0, Vector3::new(b0, bx, by), q, phi, prior)
}

/// A solve on the working responses `y` of every sample; `a0` is [`normal_matrix`]`(rels, true)`.
fn solve_working(rels: &[Rel], phi: f64, prior: &Prior, a0: &Matrix3<f64>) -> Solved {
    let (mut b0, mut bx, mut by, mut q) = (0.0, 0.0, 0.0, 0.0);
    for r in rels {
        let we = r.w * r.y;
        b0 += we;
        bx += we * r.dx;
        by += we * r.dy;
        q += we * r.y;
    }
    finish(a0, Vector3::new(b0, bx, by), q, phi, prior)
}

/// The inverse Mills ratio `pdf(z) / cdf(z)` of the standard normal, stable for very negative `z`.
fn inverse_mills(z: f64) -> f64 {
    if z < -8.0 {
        // Asymptotic series: -z - 1/z + 2/z^3 (the cdf underflows the direct form).
        return -z - 1.0 / z + 2.0 / (z * z * z);
    }
    let pdf = libm::exp(-0.5 * z * z) / libm::sqrt(core::f64::consts::TAU);
    let cdf = 0.5 * libm::erfc(-z / core::f64::consts::SQRT_2);
    pdf / cdf
}

/// Steps 2 and 3 at the chosen bearing, starting from `best` (step 1's solution).
pub fn refine(
    rels: &mut [Rel],
    tables: &[GainTable; MAX_ADAPTERS],
    phi: f64,
    prior: &Prior,
    best: Solved,
    tobit_iterations: usize,
    glm_iterations: usize,
) -> Solved {
    let any_censored = rels.iter().any(|r| r.censored);
    for r in rels.iter_mut() {
        r.data = r.rss - tables[usize::from(r.adapter)].gain_db(phi - r.boresight);
        r.y = r.data;
    }
    let a0 = normal_matrix(rels, true);
    let mut sol = best;
    let sigma = libm::sqrt(prior.noise_var);
    if any_censored {
        for _ in 0..tobit_iterations {
            for r in rels.iter_mut().filter(|r| r.censored) {
                // E[x | x < floor] for x ~ N(mu, sigma^2), floor the gain-compensated sensitivity.
                let floor = r.rss - tables[usize::from(r.adapter)].gain_db(phi - r.boresight);
                let mu = sol.predict(r);
                let z = (floor - mu) / sigma;
                r.data = (mu - sigma * inverse_mills(z)).min(floor);
                r.y = r.data;
            }
            let s = solve_working(rels, phi, prior, &a0);
            if !s.cost.is_finite() {
                break;
            }
            sol = s;
        }
    }
    for _ in 0..glm_iterations {
        for r in rels.iter_mut() {
            let eta = sol.predict(r);
            let e = (r.data - eta).min(MAX_GLM_RESIDUAL_DB);
            r.y = eta + DB_PER_NEPER * (libm::pow(10.0, e / 10.0) - 1.0);
        }
        let s = solve_working(rels, phi, prior, &a0);
        if !s.cost.is_finite() {
            break;
        }
        sol = s;
    }
    // Report the spread of the data about the final plane (dB), not of the working responses.
    let mut q = 0.0;
    for r in rels.iter() {
        let e = r.data - sol.predict(r);
        q += r.w * e * e;
    }
    Solved { cost: q, ..sol }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_mills_is_continuous_across_the_switch() {
        let a = inverse_mills(-7.999_999);
        let b = inverse_mills(-8.000_001);
        assert!((a - b).abs() < 1e-3, "{a} vs {b}");
        assert!((inverse_mills(0.0) - 0.797_884_560_8).abs() < 1e-9);
        assert!(inverse_mills(5.0) < 1e-5);
    }
}
