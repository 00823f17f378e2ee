//! One WMG layer (one access point): which measurements enter the training set, which leave,
//! and when the hyperparameters are re-optimised (annex B §III-B and the §1.3.3 extension).
//!
//! Rules, in the order [`Layer::ingest`] applies them:
//! 1. The capacity grows by `grow_per_sample` while connected, up to `max_samples`, and shrinks
//!    by `shrink_per_sample` while disconnected, down to `min_samples` (annex B §III-B).
//! 2. A reading enters when it is at least `min_spacing_m` from every kept sample (spatial
//!    sparsity), or when it disagrees with the prediction by more than `surprise_sigmas` standard
//!    deviations (and `surprise_min_db`); then the older samples within `surprise_radius_m` are
//!    outdated and dropped (those closer than the spacing always, the others while the set stays
//!    at or above the minimum; a surprise that would break the minimum is rejected).
//!    A reading whose close neighbours are all older than `refresh_age_s` replaces them
//!    (lifetime, §1.3.3).
//! 3. Over capacity, the sample with the least value d_nn · exp(-age / age_scale) leaves: old
//!    samples in dense places first.
//! 4. Old areas thin out: a sample older than `age_scale_s` whose nearest neighbour is closer
//!    than min_spacing · age / age_scale leaves (at most one per reading, never below the
//!    minimum).
//! 5. Hyperparameters are optimised when the layer becomes ready, when the capacity reaches the
//!    minimum while disconnected, and every `reoptimise_every` admitted samples (warm start).

use serde::{Deserialize, Serialize};

use crate::geom::{Point, dist2};
use crate::wmg::WmgConfig;
use crate::wmg::grf::{Grf, GrfError, Prediction};
use crate::wmg::hyper::Hyper;
use crate::wmg::optimise::{OptimiseReport, OptimiserConfig, optimise};

/// Training-set management of one layer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SamplingConfig {
    /// Smallest training set the layer shrinks to, and the size it needs to become ready.
    pub min_samples: usize,
    /// Largest training set.
    pub max_samples: usize,
    /// Capacity gained per connected reading.
    pub grow_per_sample: usize,
    /// Capacity lost per disconnected reading.
    pub shrink_per_sample: usize,
    /// Smallest distance between kept samples, m.
    pub min_spacing_m: f64,
    /// A reading this many predictive standard deviations off the mean is a surprise...
    pub surprise_sigmas: f64,
    /// ...and it must also be at least this far off, dB (fading alone moves readings by a few
    /// dB, which must not wipe out the neighbourhood).
    pub surprise_min_db: f64,
    /// Older samples this close to a surprising reading are dropped, m.
    pub surprise_radius_m: f64,
    /// Age at which a sample's value has fallen by 1/e, s.
    pub age_scale_s: f64,
    /// A reading replaces its nearest neighbour when that one is older than this, s.
    pub refresh_age_s: f64,
    /// Readings at or above this count as connected, dBm.
    pub connected_above_dbm: f64,
    /// Warm-started re-optimisation after this many admitted samples (0: never).
    pub reoptimise_every: usize,
}

impl Default for SamplingConfig {
    /// Values we chose: 10 samples 0.5 m apart are the ~5 m of travel annex B waits for; 300
    /// samples keep an update under a millisecond (see benches/wmg.rs); shrinking twice as fast
    /// as growing follows a lost AP within a few metres; -85 dBm is where 802.11n links drop
    /// to the lowest rate; 3σ but at least 6 dB (three times the 2 dB fading of annex B §IV) and
    /// 1.5 m mark a reading as surprising and its neighbourhood as outdated; two minutes is a
    /// short USAR sortie.
    fn default() -> Self {
        Self {
            min_samples: 10,
            max_samples: 300,
            grow_per_sample: 1,
            shrink_per_sample: 2,
            min_spacing_m: 0.5,
            surprise_sigmas: 3.0,
            surprise_min_db: 6.0,
            surprise_radius_m: 1.5,
            age_scale_s: 120.0,
            refresh_age_s: 60.0,
            connected_above_dbm: -85.0,
            reoptimise_every: 100,
        }
    }
}

impl SamplingConfig {
    /// Checks the limits are consistent.
    pub fn validate(&self) -> Result<(), String> {
        if self.min_samples < 3 || self.max_samples < self.min_samples {
            return Err(format!(
                "need 3 <= min_samples <= max_samples, got {} and {}",
                self.min_samples, self.max_samples
            ));
        }
        let pos = [
            self.min_spacing_m,
            self.surprise_sigmas,
            self.surprise_min_db,
            self.age_scale_s,
            self.refresh_age_s,
        ];
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !pos.iter().all(|v| positive(*v))
            || self.surprise_radius_m.is_nan()
            || self.surprise_radius_m < 0.0
        {
            return Err("spacing, surprise and age settings must be finite and positive".into());
        }
        if !self.connected_above_dbm.is_finite() {
            return Err("connected_above_dbm must be finite".into());
        }
        Ok(())
    }
}

/// What happened to one reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Admission {
    /// Far enough from every kept sample.
    Novel,
    /// Disagreed with the prediction; `dropped` outdated neighbours left.
    Surprise {
        /// Neighbours dropped.
        dropped: usize,
    },
    /// Replaced an old neighbour.
    Refresh,
    /// Too close to a fresh sample and well predicted.
    Rejected,
}

/// The result of [`Layer::ingest`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayerUpdate {
    /// What happened to the reading.
    pub admission: Admission,
    /// Samples evicted for capacity or thinned for age.
    pub evicted: usize,
    /// The re-optimisation run by this reading, if any.
    pub optimised: Option<OptimiseReport>,
}

/// One access point's radio map and its training set.
#[derive(Debug, Clone)]
pub struct Layer {
    grf: Grf,
    times: Vec<f64>,
    capacity: usize,
    connected: bool,
    ready: bool,
    since_optimise: usize,
    last_optimisation: Option<OptimiseReport>,
}

impl Layer {
    /// An empty layer with the prior hyperparameters `hyper`.
    pub fn new(hyper: Hyper, cfg: &SamplingConfig) -> Result<Self, GrfError> {
        Ok(Self {
            grf: Grf::new(hyper)?,
            times: Vec::new(),
            capacity: cfg.min_samples,
            connected: false,
            ready: false,
            since_optimise: 0,
            last_optimisation: None,
        })
    }

    /// The field conditioned on the current training set.
    pub fn grf(&self) -> &Grf {
        &self.grf
    }

    /// Time each training sample was taken, s (same order as the GRF's samples).
    pub fn sample_times(&self) -> &[f64] {
        &self.times
    }

    /// Current capacity of the training set.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Whether the last reading was at or above the connection threshold.
    pub fn connected(&self) -> bool {
        self.connected
    }

    /// True once the robot travelled far enough and the set reached the minimum (annex B: RSS
    /// prediction starts after about 5 m).
    pub fn ready(&self) -> bool {
        self.ready
    }

    /// The last hyperparameter optimisation, if any.
    pub fn last_optimisation(&self) -> Option<&OptimiseReport> {
        self.last_optimisation.as_ref()
    }

    /// Prediction at `p`, or None before the layer is ready.
    pub fn predict(&self, p: Point) -> Option<Prediction> {
        self.ready.then(|| self.grf.predict(p))
    }

    /// Feeds one reading taken at time `t` (s) at `p` with `rss` (dBm), after the robot has
    /// travelled `travelled_m` in total; `wmg` gives the sampling and optimiser settings.
    pub fn ingest(
        &mut self,
        t: f64,
        p: Point,
        rss: f64,
        travelled_m: f64,
        wmg: &WmgConfig,
    ) -> Result<LayerUpdate, GrfError> {
        let (cfg, opt, start_distance_m) = (&wmg.sampling, &wmg.optimiser, wmg.start_distance_m);
        if !(t.is_finite() && p[0].is_finite() && p[1].is_finite() && rss.is_finite()) {
            return Err(GrfError::InvalidSample {
                x: p[0],
                y: p[1],
                value: rss,
            });
        }
        // Rule 1: capacity follows the connection state.
        self.connected = rss >= cfg.connected_above_dbm;
        let mut optimise_now = false;
        let mut restarts = 0;
        if self.connected {
            self.capacity = (self.capacity + cfg.grow_per_sample).min(cfg.max_samples);
        } else {
            let before = self.capacity;
            self.capacity = before
                .saturating_sub(cfg.shrink_per_sample)
                .max(cfg.min_samples);
            if before > cfg.min_samples && self.capacity == cfg.min_samples {
                optimise_now = self.ready;
                restarts = opt.restarts;
            }
        }

        // Rule 2: admission.
        let admission = self.admit(t, p, rss, cfg)?;
        let admitted = admission != Admission::Rejected;
        if admitted {
            self.since_optimise += 1;
        }

        // Rules 3 and 4: capacity and age.
        let mut evicted = 0;
        let protect = if admitted {
            Some(self.grf.len() - 1)
        } else {
            None
        };
        while self.grf.len() > self.capacity {
            let Some(k) = self.least_valuable(t, cfg, protect) else {
                break;
            };
            self.remove(k);
            evicted += 1;
        }
        if self.grf.len() > cfg.min_samples
            && let Some(k) = self.most_crowded_old(t, cfg, protect.map(|_| self.grf.len() - 1))
        {
            self.remove(k);
            evicted += 1;
        }

        // Rule 5: readiness and re-optimisation.
        if !self.ready && travelled_m >= start_distance_m && self.grf.len() >= cfg.min_samples {
            self.ready = true;
            optimise_now = true;
            restarts = opt.restarts;
        }
        if self.ready && cfg.reoptimise_every > 0 && self.since_optimise >= cfg.reoptimise_every {
            optimise_now = true;
        }
        let optimised = if optimise_now {
            self.reoptimise(&OptimiserConfig { restarts, ..*opt })
        } else {
            None
        };
        Ok(LayerUpdate {
            admission,
            evicted,
            optimised,
        })
    }

    fn admit(
        &mut self,
        t: f64,
        p: Point,
        rss: f64,
        cfg: &SamplingConfig,
    ) -> Result<Admission, GrfError> {
        let nearest = self.nearest(p, None);
        let spacing2 = cfg.min_spacing_m * cfg.min_spacing_m;
        if nearest.is_none_or(|(_, d2)| d2 >= spacing2) {
            self.push(t, p, rss)?;
            return Ok(Admission::Novel);
        }
        if self.ready {
            let pr = self.grf.predict(p);
            let sd = (pr.var_db2 + self.grf.hyper().noise_var()).sqrt();
            if (rss - pr.mean_dbm).abs() > (cfg.surprise_sigmas * sd).max(cfg.surprise_min_db) {
                let r2 = (cfg.surprise_radius_m.max(cfg.min_spacing_m)).powi(2);
                let (mut close, mut local): (Vec<usize>, Vec<usize>) = (0..self.grf.len())
                    .filter(|&i| dist2(self.grf.points()[i], p) < r2)
                    .partition(|&i| dist2(self.grf.points()[i], p) < spacing2);
                // Sparsity forces the close ones out; the minimum size forbids going below it.
                if self.grf.len() + 1 < cfg.min_samples + close.len() {
                    return Ok(Admission::Rejected);
                }
                local.sort_by(|&a, &b| self.times[a].total_cmp(&self.times[b]));
                local.truncate(self.grf.len() + 1 - cfg.min_samples - close.len());
                close.extend(local);
                close.sort_unstable_by(|a, b| b.cmp(a));
                for &k in &close {
                    self.remove(k);
                }
                self.push(t, p, rss)?;
                return Ok(Admission::Surprise {
                    dropped: close.len(),
                });
            }
        }
        // Lifetime: every neighbour within the spacing is old, so the new reading replaces them.
        let mut close: Vec<usize> = (0..self.grf.len())
            .filter(|&i| dist2(self.grf.points()[i], p) < spacing2)
            .collect();
        if close.iter().all(|&k| t - self.times[k] > cfg.refresh_age_s)
            && self.grf.len() + 1 >= cfg.min_samples + close.len()
        {
            close.sort_unstable_by(|a, b| b.cmp(a));
            for &k in &close {
                self.remove(k);
            }
            self.push(t, p, rss)?;
            return Ok(Admission::Refresh);
        }
        Ok(Admission::Rejected)
    }

    fn push(&mut self, t: f64, p: Point, rss: f64) -> Result<(), GrfError> {
        self.grf.push(p, rss)?;
        self.times.push(t);
        Ok(())
    }

    fn remove(&mut self, k: usize) {
        self.grf.remove(k);
        self.times.remove(k);
    }

    fn nearest(&self, p: Point, skip: Option<usize>) -> Option<(usize, f64)> {
        self.grf
            .points()
            .iter()
            .enumerate()
            .filter(|(i, _)| Some(*i) != skip)
            .map(|(i, q)| (i, dist2(*q, p)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    fn nn_distances(&self) -> Vec<f64> {
        let pts = self.grf.points();
        let mut d = vec![f64::INFINITY; pts.len()];
        for i in 0..pts.len() {
            for j in 0..i {
                let d2 = dist2(pts[i], pts[j]);
                d[i] = d[i].min(d2);
                d[j] = d[j].min(d2);
            }
        }
        d.iter().map(|v| v.sqrt()).collect()
    }

    /// Rule 3: argmin of d_nn · exp(-age / age_scale).
    fn least_valuable(
        &self,
        now: f64,
        cfg: &SamplingConfig,
        protect: Option<usize>,
    ) -> Option<usize> {
        let nn = self.nn_distances();
        (0..nn.len())
            .filter(|&i| Some(i) != protect)
            .map(|i| {
                (
                    i,
                    nn[i].min(1e6) * (-(now - self.times[i]).max(0.0) / cfg.age_scale_s).exp(),
                )
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// Rule 4: the sample that violates its age-dependent spacing the most, if any does.
    fn most_crowded_old(
        &self,
        now: f64,
        cfg: &SamplingConfig,
        protect: Option<usize>,
    ) -> Option<usize> {
        let nn = self.nn_distances();
        (0..nn.len())
            .filter(|&i| Some(i) != protect)
            .map(|i| {
                let age = (now - self.times[i]).max(0.0);
                (
                    i,
                    cfg.min_spacing_m * (age / cfg.age_scale_s) / nn[i].max(1e-9),
                )
            })
            .filter(|(_, v)| *v > 1.0)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// Re-optimises the hyperparameters on the current training set and refactors.
    pub fn reoptimise(&mut self, opt: &OptimiserConfig) -> Option<OptimiseReport> {
        self.since_optimise = 0;
        match optimise(self.grf.points(), self.grf.values(), &self.grf.hyper(), opt) {
            Ok(report) => match self.grf.set_hyper(report.hyper) {
                Ok(()) => {
                    log::debug!(
                        "WMG layer re-optimised on {} samples: {:?}",
                        self.grf.len(),
                        report.hyper
                    );
                    self.last_optimisation = Some(report);
                    Some(report)
                }
                Err(e) => {
                    log::warn!("WMG layer kept its hyperparameters: {e}");
                    None
                }
            },
            Err(e) => {
                log::warn!("WMG layer kept its hyperparameters: {e}");
                None
            }
        }
    }
}
