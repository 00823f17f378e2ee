//! Our estimator: a world-frame least-squares fit of the local RSS gradient over a window of travel.
//!
//! Every adapter's samples (all five, or whichever are alive) go into a ring buffer with the
//! adapter's odometry-frame position and antenna boresight at the time; samples an adapter did not
//! hear go in as censored (below its sensitivity). Around the robot centre the RSS is a plane plus
//! the known antenna gain toward the arrival bearing `phi` ([`crate::plane_fit`]): the bearing is
//! searched on a coarse grid and refined, the plane then refitted with the censored samples and as
//! a Gamma GLM against the fading. Samples weigh `exp(-travel since / decay_m)`, so the fit follows
//! the gradient where the robot is rather than where it was. The directional gain is thereby
//! compensated with the bearing the data support, and no single adapter is indispensable: with one
//! failed, the others, the centre and the travel still span the plane (the "redundant gradient" of
//! annex C §3.2).

use core::f64::consts::{PI, TAU};

use hal::Nanos;
use hal::base::Odometry;
use hal::wifi::MAX_ADAPTERS;

use crate::angle::rotate;
use crate::calibration::Calibration;
use crate::config::{DoaConfig, WorldFitConfig};
use crate::estimate::{Estimate, angle_std, confidence};
use crate::input::Ingested;
use crate::output::DoaStatus;
use crate::path_loss::{PathLoss, PathLossLearner};
use crate::pattern::GainTable;
use crate::plane_fit::{Prior, Rel, Solved, normal_matrix, refine, solve_bearing};
use crate::window::{FitSample, SampleWindow, WINDOW_CAPACITY};
use hal::angle::wrap as wrap_pi;

/// Coarse bearings tried before refining (our choice: 10 degree steps).
const COARSE_STEPS: usize = 36;
/// Halvings of the refinement step after the coarse grid (5 degrees down to 0.3 degrees).
const REFINE_HALVINGS: usize = 5;
/// EM steps for the censored samples (our choice: two; the third changes little).
const TOBIT_ITERATIONS: usize = 2;
/// Bounds of the per-sample noise variance the fit adapts to, dB^2 (0.5 dB to 10 dB spread).
const NOISE_VAR_RANGE: (f64, f64) = (0.25, 100.0);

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
    sensitivity_dbm: f64,
    window: SampleWindow,
    scratch: [Rel; WINDOW_CAPACITY],
    tables: [GainTable; MAX_ADAPTERS],
    mounts: [[f64; 3]; MAX_ADAPTERS],
    n: usize,
    radius_m: f64,
    travel_m: f64,
    sweep_m: f64,
    last_pose: Option<[f64; 3]>,
    noise_var: f64,
    /// The last fit's local mean (gain-compensated), dBm.
    last_level_dbm: Option<f64>,
    cached: Option<Fitted>,
    calibration: Calibration,
    learner: PathLossLearner,
    /// Running mean and mean square of the fitted gradient magnitude, dB/m, and its weight: the
    /// magnitude prior's stand-in until the path loss is learned.
    magnitude_stats: [f64; 3],
}

impl WorldFit {
    /// An estimator for the adapters of `cfg` (assumed validated).
    pub fn new(cfg: &DoaConfig) -> Self {
        let omni = GainTable::new(&crate::pattern::AntennaPattern::Omni { gain_dbi: 0.0 });
        let mut tables = [omni; MAX_ADAPTERS];
        let mut mounts = [[0.0; 3]; MAX_ADAPTERS];
        let mut radius_m: f64 = 0.0;
        let mut boresights = [0.0; MAX_ADAPTERS];
        let mut offsets_m = [[0.0; 2]; MAX_ADAPTERS];
        for (i, a) in cfg.adapters.iter().enumerate().take(MAX_ADAPTERS) {
            tables[i] = GainTable::new(&a.antenna);
            mounts[i] = [a.x_m, a.y_m, a.boresight_rad];
            boresights[i] = a.boresight_rad;
            offsets_m[i] = [a.x_m, a.y_m];
            radius_m = radius_m.max(libm::hypot(a.x_m, a.y_m));
        }
        let n = cfg.adapters.len().min(MAX_ADAPTERS);
        let centre = cfg
            .adapters
            .iter()
            .position(|a| a.placement == hal::wifi::AdapterPlacement::Centre);
        let s = cfg.fit.initial_noise_std_db;
        Self {
            cfg: cfg.fit,
            sensitivity_dbm: cfg.sensitivity_dbm,
            window: SampleWindow::default(),
            scratch: [Rel::default(); WINDOW_CAPACITY],
            tables,
            mounts,
            n,
            radius_m,
            travel_m: 0.0,
            sweep_m: 0.0,
            last_pose: None,
            noise_var: s * s,
            last_level_dbm: None,
            cached: None,
            calibration: Calibration::new(
                cfg.calibration,
                n,
                centre,
                tables,
                boresights,
                offsets_m,
            ),
            learner: PathLossLearner::new(cfg.fit.path_loss),
            magnitude_stats: [0.0; 3],
        }
    }

    /// The adapters' gain offsets the calibration has found so far, dB.
    pub fn gain_offsets_db(&self) -> &[f64; MAX_ADAPTERS] {
        self.calibration.offsets_db()
    }

    /// Turns on the spot the calibration has fitted.
    pub fn calibration_turns(&self) -> u16 {
        self.calibration.turns()
    }

    /// The path-loss model learned so far.
    pub fn path_loss(&self) -> Option<PathLoss> {
        self.learner.model()
    }

    /// Forgets every sample (a new AP, a reset).
    pub fn reset(&mut self) {
        self.window.clear();
        self.cached = None;
        self.last_level_dbm = None;
        let s = self.cfg.initial_noise_std_db;
        self.noise_var = s * s;
        // The path loss belongs to the AP; the gain offsets belong to the adapters and stay.
        self.learner.reset();
        self.magnitude_stats = [0.0; 3];
        self.calibration.abandon_turn();
    }

    /// Advances the travel counters: the centre's path, and the path swept by the adapters
    /// (the centre's plus the corners' arc when turning).
    pub fn observe_pose(&mut self, odom: &Odometry) {
        let pose = [odom.x_m, odom.y_m, odom.yaw_rad];
        if let Some(last) = self.last_pose {
            let step = libm::hypot(pose[0] - last[0], pose[1] - last[1]);
            self.travel_m += step;
            self.sweep_m += step + self.radius_m * libm::fabs(wrap_pi(pose[2] - last[2]));
        }
        self.last_pose = Some(pose);
    }

    /// Stores this cycle's new samples (and censored ones) at the adapters' odometry-frame positions.
    pub fn add(&mut self, now: Nanos, odom: &Odometry, new: &Ingested) {
        self.calibration
            .set_ap_hint(self.learner.model().map(|m| m.ap_m));
        self.calibration.observe(
            [odom.x_m, odom.y_m, odom.yaw_rad],
            odom.linear_mps,
            &new.raw,
            // Not the fit's gradient: before the first calibration it carries the very offsets
            // being calibrated (on the matrix it made the calibration worse, not better).
            None,
        );
        let (s, c) = libm::sincos(odom.yaw_rad);
        for i in 0..self.n {
            let censored = new.censored[i] && self.cfg.censor_unheard;
            let r = if censored {
                self.sensitivity_dbm
            } else {
                new.raw[i]
            };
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
                sweep_m: self.sweep_m,
                stamp_ns: now,
                adapter: i as u8,
                censored,
                merged: 1,
            };
            self.window.push(
                sample,
                self.cfg.merge_spacing_m,
                self.cfg.merge_rotation_rad,
            );
        }
    }

    /// The gradient at the robot centre, refitted when `new_data`, else the last fit turned into
    /// the current robot frame.
    pub fn estimate(
        &mut self,
        now: Nanos,
        odom: &Odometry,
        new_data: bool,
    ) -> Result<Estimate, DoaStatus> {
        if new_data || self.cached.is_none() {
            self.cached = None;
            self.cached = Some(self.fit(now, [odom.x_m, odom.y_m])?);
        }
        let Some(f) = self.cached else {
            return Err(DoaStatus::NoInput);
        };
        Ok(Estimate {
            gradient_robot: rotate(f.g_world, -odom.yaw_rad),
            angle_std_rad: angle_std(f.g_world, f.cov),
            adapters_used: f.adapters,
        })
    }

    /// The recent fits' mean gradient magnitude and its relative spread, once there are some
    /// (our choice: a total weight of 5 fits of full confidence).
    fn empirical_magnitude(&self) -> Option<(f64, f64)> {
        let [s, s2, w] = self.magnitude_stats;
        if w < 5.0 {
            return None;
        }
        let mean = s / w;
        let var = (s2 / w - mean * mean).max(0.0);
        (mean > 0.0).then(|| (mean, libm::sqrt(var) / mean))
    }

    /// Copies the window's current samples into the scratch array; returns their count, the
    /// adapters heard, and the path the adapters swept since the oldest.
    fn select(&mut self, now: Nanos, centre: [f64; 2]) -> (usize, u8, f64) {
        let cfg = &self.cfg;
        let max_age = hal::clock::secs_to_nanos(cfg.max_age_s);
        let (mut n, mut mask, mut oldest) = (0usize, 0u8, self.sweep_m);
        // Near the AP the gradient turns within a fraction of the distance: shorten the decay.
        let learned = self.learner.model();
        let near = self.last_level_dbm.map_or(f64::INFINITY, |l| {
            cfg.near_field_decay_fraction * Prior::new(cfg, 1.0, learned, centre).distance_m(l)
        });
        let offsets = *self.calibration.offsets_db();
        let decay = if near > 0.0 {
            cfg.decay_m.min(near)
        } else {
            cfg.decay_m
        };
        for s in self.window.iter() {
            let behind = self.travel_m - s.travel_m;
            if behind > cfg.window_m || now.saturating_sub(s.stamp_ns) > max_age {
                continue;
            }
            self.scratch[n] = Rel {
                dx: s.x_m - centre[0],
                dy: s.y_m - centre[1],
                boresight: s.boresight_rad,
                // The calibrated gain offset: the pattern alone is the robot file's.
                rss: s.rss_dbm - offsets[usize::from(s.adapter) % MAX_ADAPTERS],
                w: libm::exp(-behind / decay),
                adapter: s.adapter,
                censored: s.censored,
                data: 0.0,
                y: 0.0,
            };
            n += 1;
            if !s.censored {
                mask |= 1 << s.adapter;
            }
            oldest = oldest.min(s.sweep_m);
        }
        (n, mask, self.sweep_m - oldest)
    }

    /// Selects the window, checks it, and solves the fit about `centre`.
    fn fit(&mut self, now: Nanos, centre: [f64; 2]) -> Result<Fitted, DoaStatus> {
        let (n, mask, travel) = self.select(now, centre);
        let heard = self.scratch[..n].iter().filter(|r| !r.censored).count();
        if heard == 0 {
            return Err(DoaStatus::NoInput);
        }
        let used = mask.count_ones() as u8;
        if spread_m(&self.scratch[..n]) < self.cfg.min_spread_m {
            return Err(if used < 3 {
                DoaStatus::TooFewAdapters
            } else {
                DoaStatus::IllConditioned
            });
        }
        if travel < self.cfg.min_travel_m {
            return Err(DoaStatus::NotEnoughTravel);
        }
        let empirical = self.empirical_magnitude();
        let rels = &mut self.scratch[..n];
        let prior = Prior::with_fallback(
            &self.cfg,
            self.noise_var,
            self.learner.model(),
            centre,
            empirical,
        );
        let a0 = normal_matrix(rels, false);
        let (mut phi, mut best) = (0.0, Solved::worst());
        for k in 0..COARSE_STEPS {
            let p = -PI + TAU * k as f64 / COARSE_STEPS as f64;
            let s = solve_bearing(rels, &self.tables, p, &prior, &a0);
            if s.cost < best.cost {
                (phi, best) = (p, s);
            }
        }
        let mut step = TAU / COARSE_STEPS as f64 / 2.0;
        for _ in 0..REFINE_HALVINGS {
            for p in [phi - step, phi + step] {
                let s = solve_bearing(rels, &self.tables, p, &prior, &a0);
                if s.cost < best.cost {
                    (phi, best) = (p, s);
                }
            }
            step /= 2.0;
        }
        if !best.cost.is_finite() {
            return Err(DoaStatus::IllConditioned);
        }
        let iterations = usize::from(self.cfg.glm_iterations);
        let best = refine(
            rels,
            &self.tables,
            phi,
            &prior,
            best,
            TOBIT_ITERATIONS,
            iterations,
        );
        let weight: f64 = rels.iter().map(|r| r.w).sum();
        let measured =
            (best.cost / (weight - 3.0).max(1.0)).clamp(NOISE_VAR_RANGE.0, NOISE_VAR_RANGE.1);
        // The noise level changes slowly (LOS / NLOS); smooth it over about five fits (our choice).
        self.noise_var += 0.2 * (measured - self.noise_var);
        self.last_level_dbm = Some(best.theta[0]);
        let v = self.noise_var;
        let inv = &best.inv;
        let fitted = Fitted {
            g_world: [best.theta[1], best.theta[2]],
            cov: [
                [v * inv[(1, 1)], v * inv[(1, 2)]],
                [v * inv[(2, 1)], v * inv[(2, 2)]],
            ],
            adapters: used,
        };
        // The fit's bearing and level teach the path-loss model its own prior will use.
        let w = confidence(
            angle_std(fitted.g_world, fitted.cov),
            self.cfg.confidence_angle_rad,
        );
        self.learner
            .add(self.travel_m, centre, fitted.g_world, w, best.theta[0]);
        let m = libm::hypot(fitted.g_world[0], fitted.g_world[1]);
        if m.is_finite() && w.is_finite() {
            // Exponential memory of about 50 fits (10 s at 5 Hz; our choice).
            let s = &mut self.magnitude_stats;
            s[0] = 0.98 * s[0] + w * m;
            s[1] = 0.98 * s[1] + w * m * m;
            s[2] = 0.98 * s[2] + w;
        }
        Ok(fitted)
    }
}

/// Spread of the sample positions across their weakest axis, m (root of the smaller eigenvalue
/// of their covariance).
fn spread_m(rels: &[Rel]) -> f64 {
    let n = rels.len() as f64;
    if rels.is_empty() {
        return 0.0;
    }
    let (mx, my) = rels
        .iter()
        .fold((0.0, 0.0), |(x, y), r| (x + r.dx / n, y + r.dy / n));
    let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
    for r in rels {
        cxx += (r.dx - mx) * (r.dx - mx) / n;
        cxy += (r.dx - mx) * (r.dy - my) / n;
        cyy += (r.dy - my) * (r.dy - my) / n;
    }
    let h = (cxx - cyy) / 2.0;
    let min_eig = (cxx + cyy) / 2.0 - libm::sqrt(h * h + cxy * cxy);
    libm::sqrt(min_eig.max(0.0))
}
