//! Our estimator: a world-frame least-squares fit of the local RSS gradient over a window of travel.
//!
//! Every adapter's samples (all five, or whichever are alive) go into a ring buffer with the
//! adapter's odometry-frame position and antenna boresight at the time. Around the robot centre
//! `p` the RSS is modelled as a plane plus the known antenna gain toward the arrival bearing `phi`:
//!
//! `r_k = c + g . (p_k - p) + G_j(phi - psi_k) + e_k`,
//!
//! with `G_j` the gain pattern of adapter `j` and `psi_k` its boresight. The path-loss part of the
//! gradient points along `phi` (annex B eq. 1: it falls with distance from the AP); shadowing bends
//! the gradient off it, which a Gaussian prior of spread `cross_gradient_std_db_per_m` on the
//! component of `g` across `phi` expresses. For a fixed `phi` this is a 3 x 3 regularised linear
//! least-squares problem; `phi` is found by a coarse grid and a local refinement. The directional
//! gain is thereby compensated with the bearing the data support instead of one guessed in advance,
//! and no single adapter is indispensable: with one corner failed the others, the centre and the
//! travel still span the plane (the "redundant gradient" of annex C §3.2).

use core::f64::consts::{PI, TAU};

use hal::Nanos;
use hal::base::Odometry;
use hal::wifi::MAX_ADAPTERS;
use nalgebra::{Matrix3, Vector3};

use crate::angle::{rotate, wrap_pi};
use crate::config::{DoaConfig, WorldFitConfig};
use crate::estimate::{Estimate, angle_std};
use crate::input::Ingested;
use crate::output::DoaStatus;
use crate::pattern::GainTable;
use crate::window::{FitSample, SampleWindow, WINDOW_CAPACITY};

/// Coarse bearings tried before refining (our choice: 10 degree steps).
const COARSE_STEPS: usize = 36;
/// Halvings of the refinement step after the coarse grid (5 degrees down to 0.3 degrees).
const REFINE_HALVINGS: usize = 5;
/// Bounds of the per-sample noise variance the fit adapts to, dB^2 (0.5 dB to 10 dB spread).
const NOISE_VAR_RANGE: (f64, f64) = (0.25, 100.0);

/// A sample relative to the robot centre, compacted for the inner loop.
#[derive(Debug, Clone, Copy, Default)]
struct Rel {
    dx: f64,
    dy: f64,
    boresight: f64,
    rss: f64,
    w: f64,
    adapter: u8,
}

#[derive(Debug, Clone, Copy)]
struct Fitted {
    g_world: [f64; 2],
    cov: [[f64; 2]; 2],
    adapters: u8,
}

/// The world-frame least-squares gradient estimator.
#[derive(Debug, Clone)]
pub struct WorldFit {
    cfg: WorldFitConfig,
    window: SampleWindow,
    scratch: [Rel; WINDOW_CAPACITY],
    tables: [GainTable; MAX_ADAPTERS],
    mounts: [[f64; 3]; MAX_ADAPTERS],
    n: usize,
    radius_m: f64,
    travel_m: f64,
    last_pose: Option<[f64; 3]>,
    noise_var: f64,
    cached: Option<Fitted>,
}

impl WorldFit {
    /// An estimator for the adapters of `cfg` (assumed validated).
    pub fn new(cfg: &DoaConfig) -> Self {
        let omni = GainTable::new(&crate::pattern::AntennaPattern::Omni { gain_dbi: 0.0 });
        let mut tables = [omni; MAX_ADAPTERS];
        let mut mounts = [[0.0; 3]; MAX_ADAPTERS];
        let mut radius_m: f64 = 0.0;
        for (i, a) in cfg.adapters.iter().enumerate().take(MAX_ADAPTERS) {
            tables[i] = GainTable::new(&a.antenna);
            mounts[i] = [a.x_m, a.y_m, a.boresight_rad];
            radius_m = radius_m.max(libm::hypot(a.x_m, a.y_m));
        }
        let s = cfg.fit.initial_noise_std_db;
        Self {
            cfg: cfg.fit,
            window: SampleWindow::default(),
            scratch: [Rel::default(); WINDOW_CAPACITY],
            tables,
            mounts,
            n: cfg.adapters.len().min(MAX_ADAPTERS),
            radius_m,
            travel_m: 0.0,
            last_pose: None,
            noise_var: s * s,
            cached: None,
        }
    }

    /// Forgets every sample (a new AP, a reset).
    pub fn reset(&mut self) {
        self.window.clear();
        self.cached = None;
        let s = self.cfg.initial_noise_std_db;
        self.noise_var = s * s;
    }

    /// Advances the travel counter: centre displacement plus the corners' arc when turning.
    pub fn observe_pose(&mut self, odom: &Odometry) {
        let pose = [odom.x_m, odom.y_m, odom.yaw_rad];
        if let Some(last) = self.last_pose {
            let turn = libm::fabs(wrap_pi(pose[2] - last[2]));
            self.travel_m += libm::hypot(pose[0] - last[0], pose[1] - last[1]) + self.radius_m * turn;
        }
        self.last_pose = Some(pose);
    }

    /// Stores this cycle's new samples at the adapters' odometry-frame positions.
    pub fn add(&mut self, now: Nanos, odom: &Odometry, new: &Ingested) {
        let (s, c) = libm::sincos(odom.yaw_rad);
        for i in 0..self.n {
            let r = new.raw[i];
            if !r.is_finite() {
                continue;
            }
            let [mx, my, mb] = self.mounts[i];
            let sample = FitSample {
                x_m: odom.x_m + c * mx - s * my,
                y_m: odom.y_m + s * mx + c * my,
                boresight_rad: wrap_pi(odom.yaw_rad + mb),
                rss_dbm: r,
                travel_m: self.travel_m,
                stamp_ns: now,
                adapter: i as u8,
                merged: 1,
            };
            self.window.push(sample, self.cfg.merge_spacing_m, self.cfg.merge_rotation_rad);
        }
    }

    /// The gradient at the robot centre, refitted when `new_data`, else the last fit turned into
    /// the current robot frame.
    pub fn estimate(&mut self, now: Nanos, odom: &Odometry, new_data: bool) -> Result<Estimate, DoaStatus> {
        if new_data || self.cached.is_none() {
            self.cached = None;
            self.cached = Some(self.fit(now, [odom.x_m, odom.y_m])?);
        }
        let Some(f) = self.cached else { return Err(DoaStatus::NoInput) };
        Ok(Estimate {
            gradient_robot: rotate(f.g_world, -odom.yaw_rad),
            angle_std_rad: angle_std(f.g_world, f.cov),
            adapters_used: f.adapters,
        })
    }

    /// Selects the window, checks it, and solves the fit about `centre`.
    fn fit(&mut self, now: Nanos, centre: [f64; 2]) -> Result<Fitted, DoaStatus> {
        let cfg = self.cfg;
        let max_age = hal::clock::secs_to_nanos(cfg.max_age_s);
        let mut n = 0usize;
        let mut mask = 0u8;
        let mut oldest = self.travel_m;
        let (mut sx, mut sy) = (0.0, 0.0);
        for s in self.window.iter() {
            if self.travel_m - s.travel_m > cfg.window_m || now.saturating_sub(s.stamp_ns) > max_age {
                continue;
            }
            let rel = Rel {
                dx: s.x_m - centre[0],
                dy: s.y_m - centre[1],
                boresight: s.boresight_rad,
                rss: s.rss_dbm,
                w: 1.0,
                adapter: s.adapter,
            };
            self.scratch[n] = rel;
            n += 1;
            mask |= 1 << s.adapter;
            oldest = oldest.min(s.travel_m);
            sx += rel.dx;
            sy += rel.dy;
        }
        if n == 0 {
            return Err(DoaStatus::NoInput);
        }
        let used = mask.count_ones() as u8;
        // Spread of the positions across their weakest axis: is the plane observable?
        let (mx, my) = (sx / n as f64, sy / n as f64);
        let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
        for r in &self.scratch[..n] {
            cxx += (r.dx - mx) * (r.dx - mx);
            cxy += (r.dx - mx) * (r.dy - my);
            cyy += (r.dy - my) * (r.dy - my);
        }
        let (cxx, cxy, cyy) = (cxx / n as f64, cxy / n as f64, cyy / n as f64);
        let half_tr = (cxx + cyy) / 2.0;
        let h = (cxx - cyy) / 2.0;
        let min_eig = half_tr - libm::sqrt(h * h + cxy * cxy);
        if !(min_eig >= cfg.min_spread_m * cfg.min_spread_m) {
            return Err(if used < 3 { DoaStatus::TooFewAdapters } else { DoaStatus::IllConditioned });
        }
        if self.travel_m - oldest < cfg.min_travel_m {
            return Err(DoaStatus::NotEnoughTravel);
        }
        let rels = &mut self.scratch[..n];
        let prior = Prior::new(&cfg, self.noise_var);
        let a0 = normal_matrix(rels);
        let (mut phi, mut best) = (0.0, Solved::worst());
        for k in 0..COARSE_STEPS {
            let p = -PI + TAU * k as f64 / COARSE_STEPS as f64;
            let s = solve(rels, &self.tables, p, &prior, &a0);
            if s.cost < best.cost {
                (phi, best) = (p, s);
            }
        }
        let mut step = TAU / COARSE_STEPS as f64 / 2.0;
        for _ in 0..REFINE_HALVINGS {
            for p in [phi - step, phi + step] {
                let s = solve(rels, &self.tables, p, &prior, &a0);
                if s.cost < best.cost {
                    (phi, best) = (p, s);
                }
            }
            step /= 2.0;
        }
        if !best.cost.is_finite() {
            return Err(DoaStatus::IllConditioned);
        }
        if cfg.huber_k > 0.0 {
            // One robust re-weighting at the chosen bearing: deep fades weigh less (Huber).
            let lim = cfg.huber_k * libm::sqrt(self.noise_var);
            for r in rels.iter_mut() {
                let e = r.rss - self.tables[usize::from(r.adapter)].gain_db(phi - r.boresight) - best.predict(r);
                r.w = if libm::fabs(e) > lim { lim / libm::fabs(e) } else { 1.0 };
            }
            let s = solve(rels, &self.tables, phi, &prior, &normal_matrix(rels));
            if s.cost.is_finite() {
                best = s;
            }
        }
        let dof = (n as f64 - 3.0).max(1.0);
        let measured = (best.cost / dof).clamp(NOISE_VAR_RANGE.0, NOISE_VAR_RANGE.1);
        // The noise level changes slowly (LOS / NLOS); smooth it over about five fits (our choice).
        self.noise_var += 0.2 * (measured - self.noise_var);
        let v = self.noise_var;
        Ok(Fitted {
            g_world: [best.theta[1], best.theta[2]],
            cov: [[v * best.inv[(1, 1)], v * best.inv[(1, 2)]], [v * best.inv[(2, 1)], v * best.inv[(2, 2)]]],
            adapters: used,
        })
    }
}

/// The prior on the gradient `g` for arrival bearing `phi` (unit vector `u`, `n` across it).
///
/// Annex B eq. 1 makes the path-loss part of the gradient point along `u` with magnitude
/// `m = 10 eta / (d ln 10)`; shadowing adds a random part of spread `cross_gradient_std` in every
/// direction. With `d` read from the local mean through the nominal log-distance model (the
/// model-based prior of annex B eq. 5, with the bearing standing in for the unknown source
/// position), `g ~ N(m u, s^2 I + (r m)^2 u u^T)`; `r` is the relative spread of `m`. Without
/// the magnitude prior, the part along `u` is free and only the part across is held.
#[derive(Debug, Clone, Copy)]
struct Prior {
    noise_var: f64,
    cross_var: f64,
    along_rel_var: f64,
    magnitude_on: bool,
    rss_1m_dbm: f64,
    eta: f64,
}

impl Prior {
    fn new(cfg: &WorldFitConfig, noise_var: f64) -> Self {
        let s = cfg.cross_gradient_std_db_per_m;
        Self {
            noise_var,
            cross_var: s * s,
            along_rel_var: cfg.magnitude_rel_std * cfg.magnitude_rel_std,
            magnitude_on: cfg.magnitude_prior,
            rss_1m_dbm: cfg.prior_rss_1m_dbm,
            eta: cfg.prior_path_loss_exponent,
        }
    }

    /// The prior magnitude along the bearing for a local mean of `rss_dbm` (0 when off).
    fn magnitude(&self, rss_dbm: f64) -> f64 {
        if !self.magnitude_on || !rss_dbm.is_finite() {
            return 0.0;
        }
        // annex B eq. 1 solved for d; closer than 0.5 m (our choice) the model is not trusted.
        let d = libm::pow(10.0, (self.rss_1m_dbm - rss_dbm) / (10.0 * self.eta)).max(0.5);
        10.0 * self.eta / (d * core::f64::consts::LN_10)
    }
}

/// The solution of the fit for one bearing.
#[derive(Debug, Clone, Copy)]
struct Solved {
    cost: f64,
    theta: Vector3<f64>,
    inv: Matrix3<f64>,
}

impl Solved {
    fn worst() -> Self {
        Self { cost: f64::INFINITY, theta: Vector3::zeros(), inv: Matrix3::zeros() }
    }

    fn predict(&self, r: &Rel) -> f64 {
        self.theta[0] + self.theta[1] * r.dx + self.theta[2] * r.dy
    }
}

/// The normal matrix `sum w h h^T` of the plane, `h = (1, dx, dy)`; it does not depend on the bearing.
fn normal_matrix(rels: &[Rel]) -> Matrix3<f64> {
    let (mut s, mut sx, mut sy, mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for r in rels {
        s += r.w;
        sx += r.w * r.dx;
        sy += r.w * r.dy;
        sxx += r.w * r.dx * r.dx;
        sxy += r.w * r.dx * r.dy;
        syy += r.w * r.dy * r.dy;
    }
    Matrix3::new(s, sx, sy, sx, sxx, sxy, sy, sxy, syy)
}

/// Weighted, regularised least squares for bearing `phi`: minimises
/// `sum w (r - G(phi - psi) - c - g . d)^2 + v (g - mu)^T P^-1 (g - mu)` (see [`Prior`]);
/// `a0` is [`normal_matrix`] of the same samples and weights.
fn solve(rels: &[Rel], tables: &[GainTable; MAX_ADAPTERS], phi: f64, prior: &Prior, a0: &Matrix3<f64>) -> Solved {
    let (mut b0, mut bx, mut by, mut q) = (0.0, 0.0, 0.0, 0.0);
    for r in rels {
        let e = r.rss - tables[usize::from(r.adapter)].gain_db(phi - r.boresight);
        let we = r.w * e;
        b0 += we;
        bx += we * r.dx;
        by += we * r.dy;
        q += we * e;
    }
    let (s, c) = libm::sincos(phi);
    let along = Vector3::new(0.0, c, s);
    let across = Vector3::new(0.0, -s, c);
    // The mean compensated RSS stands for the local mean when the prior reads a distance from it.
    let m = prior.magnitude(b0 / a0[(0, 0)]);
    let inv_along = 1.0 / (prior.cross_var + prior.along_rel_var * m * m);
    let v = prior.noise_var;
    let a = a0
        + across * across.transpose() * (v / prior.cross_var)
        + along * along.transpose() * (v * inv_along * f64::from(u8::from(prior.magnitude_on)));
    let b = Vector3::new(b0, bx, by) + along * (v * inv_along * m);
    q += v * inv_along * m * m;
    let Some(chol) = a.cholesky() else { return Solved::worst() };
    let theta = chol.solve(&b);
    let cost = q - theta.dot(&b);
    Solved { cost, theta, inv: chol.inverse() }
}
