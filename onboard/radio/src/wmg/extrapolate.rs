//! A radio map that extrapolates (issue 10): annex B's log-distance model as the GRF's mean
//! function, with the AP position, its power, the path-loss exponent and the loss per wall all
//! learned from the layer's own samples; the GRF models what the model leaves (shadowing).
//!
//! `m(x) = P0 - 10 η log10(|x - a|) - w · n(a, x)`, where `n` counts the walls of the robot's own
//! map (building footprints) that the ray from the AP `a` to `x` crosses. Nothing here reads the
//! simulator: the footprints are the map the robot plans on.
//!
//! The AP position is not identifiable from a few metres of samples (a far, strong AP looks like
//! a near, weak one), so the model is an average over hypotheses: every candidate position on a
//! grid over the site gets its least-squares (P0, η, w) and a weight from its fit, and the map's
//! mean and variance are those of the mixture. Where the hypotheses disagree the map says so
//! through its variance, which the hierarchical objective and α_r respect.

use serde::{Deserialize, Serialize};

use crate::geom::{GridSpec, Point, dist2};
use crate::wmg::grf::{Grf, Prediction};
use crate::wmg::hyper::Hyper;
use crate::wmg::map::RadioMap;
use crate::wmg::optimise::{OptimiserConfig, optimise};

/// An axis-aligned building footprint of the robot's map, m; each of its sides is a wall.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Footprint {
    /// Lower-left corner.
    pub min: Point,
    /// Upper-right corner.
    pub max: Point,
}

impl Footprint {
    /// Sides of the footprint the segment `a`-`b` crosses (0 to 4).
    pub fn walls_crossed(&self, a: Point, b: Point) -> u32 {
        let c = [
            self.min,
            [self.max[0], self.min[1]],
            self.max,
            [self.min[0], self.max[1]],
        ];
        (0..4)
            .filter(|&k| segments_cross(a, b, c[k], c[(k + 1) % 4]))
            .count() as u32
    }
}

fn segments_cross(p: Point, q: Point, a: Point, b: Point) -> bool {
    let orient = |u: Point, v: Point, w: Point| {
        (v[0] - u[0]) * (w[1] - u[1]) - (v[1] - u[1]) * (w[0] - u[0])
    };
    let (d1, d2) = (orient(a, b, p), orient(a, b, q));
    let (d3, d4) = (orient(p, q, a), orient(p, q, b));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// Walls of `footprints` crossed by the ray `a`-`b`.
pub fn walls_crossed(footprints: &[Footprint], a: Point, b: Point) -> u32 {
    footprints.iter().map(|f| f.walls_crossed(a, b)).sum()
}

/// How the path-loss mean is fitted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PathLossConfig {
    /// Spacing of the candidate AP positions, m.
    pub candidate_spacing_m: f64,
    /// Hypotheses kept in the mixture.
    pub hypotheses: usize,
    /// Weak prior on η (mean, standard deviation) and the range it is kept in.
    pub eta_prior: [f64; 2],
    /// Range of η.
    pub eta_range: [f64; 2],
    /// Weak prior on the loss per wall, dB (mean, standard deviation).
    pub wall_prior_db: [f64; 2],
    /// Range of the loss per wall, dB.
    pub wall_range_db: [f64; 2],
    /// Residual scale the fit assumes, dB (weights the priors against the data).
    pub residual_db: f64,
    /// Samples closer than this count as one for the hypotheses' weights, m: shadowing makes
    /// neighbouring readings one observation, and counting them all would make the mixture
    /// certain of an AP it has not located.
    pub independent_spacing_m: f64,
    /// Samples (not at the floor) needed before the model is fitted.
    pub min_samples: usize,
    /// Cell of the precomputed map, m.
    pub map_cell_m: f64,
    /// Smallest kernel amplitude of the residual GRF, dB.
    pub residual_min_sigma_c_db: f64,
    /// Longest kernel width of the residual GRF, m: residuals are shadowing, which varies
    /// over metres; a trend over the site is the model's to explain (with a site-wide width
    /// the residual GRF turned certain everywhere).
    pub residual_max_sigma_w_m: f64,
}

impl Default for PathLossConfig {
    /// Our choices: a 1 m candidate grid (finer than the fit can tell apart from a 6 m loop);
    /// 32 hypotheses; η ~ 2.5 ± 1 in [1.5, 5] (free space is 2, cluttered sites 3-4); 8 ± 8 dB a
    /// wall in [0, 30] (plasterboard to concrete); 4 dB residuals (the map's σ_n); readings 2 m
    /// apart as independent; 1 m map cells; residual σ_c at least 3 dB and σ_w at most 10 m.
    fn default() -> Self {
        Self {
            candidate_spacing_m: 1.0,
            hypotheses: 32,
            eta_prior: [2.5, 1.0],
            eta_range: [1.5, 5.0],
            wall_prior_db: [8.0, 8.0],
            wall_range_db: [0.0, 30.0],
            residual_db: 4.0,
            independent_spacing_m: 2.0,
            min_samples: 10,
            map_cell_m: 1.0,
            residual_min_sigma_c_db: 3.0,
            residual_max_sigma_w_m: 10.0,
        }
    }
}

impl PathLossConfig {
    /// Checks the settings are usable.
    pub fn validate(&self) -> Result<(), String> {
        let pos = [
            self.candidate_spacing_m,
            self.eta_prior[1],
            self.wall_prior_db[1],
            self.residual_db,
            self.independent_spacing_m,
            self.map_cell_m,
            self.residual_min_sigma_c_db,
            self.residual_max_sigma_w_m,
        ];
        let ordered = |r: [f64; 2]| r[0].is_finite() && r[1].is_finite() && r[0] <= r[1];
        if !pos.iter().all(|v| v.is_finite() && *v > 0.0)
            || !ordered(self.eta_range)
            || !ordered(self.wall_range_db)
            || self.eta_range[0] <= 0.0
            || self.hypotheses == 0
            || self.min_samples < 3
        {
            return Err(format!(
                "path-loss model settings are inconsistent: {self:?}"
            ));
        }
        Ok(())
    }
}

/// One AP hypothesis and its fitted parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ApHypothesis {
    /// AP position, m.
    pub ap: Point,
    /// RSS at 1 m, dBm.
    pub p0_dbm: f64,
    /// Path-loss exponent.
    pub eta: f64,
    /// Loss per wall crossed, dB.
    pub wall_db: f64,
    /// Weight in the mixture (the weights sum to 1).
    pub weight: f64,
}

impl ApHypothesis {
    fn mean(&self, footprints: &[Footprint], p: Point) -> f64 {
        let d = dist2(self.ap, p).sqrt().max(MIN_DISTANCE_M);
        self.p0_dbm
            - 10.0 * self.eta * d.log10()
            - self.wall_db * f64::from(walls_crossed(footprints, self.ap, p))
    }
}

/// The model is not evaluated closer to an AP than this, m (keeps log10 finite).
const MIN_DISTANCE_M: f64 = 0.5;

/// The fitted mixture of AP hypotheses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PathLossModel {
    /// The hypotheses, best first.
    pub hypotheses: Vec<ApHypothesis>,
    /// Samples it was fitted on (not at the floor / at the floor).
    pub samples: [usize; 2],
}

/// A reading at or below this above the floor is a lost link: a bound, not a value, dB.
const FLOOR_MARGIN_DB: f64 = 0.5;

impl PathLossModel {
    /// Fits the mixture to `samples` (position, RSS); readings at `floor_dbm` are where the
    /// link was lost and only say the RSS was no higher. Candidates cover `bounds`. None when
    /// there are too few readings.
    pub fn fit(
        samples: &[(Point, f64)],
        floor_dbm: f64,
        footprints: &[Footprint],
        bounds: [Point; 2],
        cfg: &PathLossConfig,
    ) -> Option<Self> {
        let (heard, lost): (Vec<_>, Vec<_>) = samples
            .iter()
            .copied()
            .filter(|(p, v)| p[0].is_finite() && p[1].is_finite() && v.is_finite())
            .partition(|(_, v)| *v > floor_dbm + FLOOR_MARGIN_DB);
        if heard.len() < cfg.min_samples {
            return None;
        }
        let n = (heard.len() + lost.len()) as f64;
        let n_eff = independent_count(samples, cfg.independent_spacing_m) as f64;
        let scale = (n_eff / n).min(1.0) / (cfg.residual_db * cfg.residual_db);
        let step = cfg.candidate_spacing_m;
        let nx = ((bounds[1][0] - bounds[0][0]) / step).ceil().max(1.0) as usize;
        let ny = ((bounds[1][1] - bounds[0][1]) / step).ceil().max(1.0) as usize;
        let mut scored: Vec<(f64, ApHypothesis)> = Vec::with_capacity(nx * ny);
        for i in 0..nx {
            for j in 0..ny {
                let ap = [
                    bounds[0][0] + (i as f64 + 0.5) * step,
                    bounds[0][1] + (j as f64 + 0.5) * step,
                ];
                let (h, sse) = fit_at(ap, &heard, &lost, floor_dbm, footprints, cfg);
                scored.push((sse * scale, h));
            }
        }
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        scored.truncate(cfg.hypotheses);
        let best = scored.first()?.0;
        let mut hypotheses: Vec<ApHypothesis> = scored
            .into_iter()
            .map(|(s, h)| ApHypothesis {
                weight: (-(s - best) / 2.0).exp(),
                ..h
            })
            .collect();
        let total: f64 = hypotheses.iter().map(|h| h.weight).sum();
        for h in &mut hypotheses {
            h.weight /= total;
        }
        Some(Self {
            hypotheses,
            samples: [heard.len(), lost.len()],
        })
    }

    /// Mixture mean and variance of the model at `p`, dBm and dB².
    pub fn predict(&self, footprints: &[Footprint], p: Point) -> (f64, f64) {
        let means: Vec<(f64, f64)> = self
            .hypotheses
            .iter()
            .map(|h| (h.weight, h.mean(footprints, p)))
            .collect();
        let mean: f64 = means.iter().map(|(w, m)| w * m).sum();
        let var: f64 = means.iter().map(|(w, m)| w * (m - mean) * (m - mean)).sum();
        (mean, var)
    }

    /// The most likely hypothesis.
    pub fn best(&self) -> Option<&ApHypothesis> {
        self.hypotheses.first()
    }

    /// The mixture's mean AP position, m.
    pub fn mean_ap(&self) -> Point {
        self.hypotheses.iter().fold([0.0, 0.0], |acc, h| {
            [acc[0] + h.weight * h.ap[0], acc[1] + h.weight * h.ap[1]]
        })
    }
}

/// Samples left when no two are closer than `spacing` (greedy, in order).
fn independent_count(samples: &[(Point, f64)], spacing: f64) -> usize {
    thin(samples, spacing).len()
}

/// The samples no two of which are closer than `spacing` (greedy, in order).
pub fn thin(samples: &[(Point, f64)], spacing: f64) -> Vec<(Point, f64)> {
    let s2 = spacing * spacing;
    let mut kept: Vec<(Point, f64)> = Vec::new();
    for &(p, v) in samples {
        if kept.iter().all(|(k, _)| dist2(*k, p) >= s2) {
            kept.push((p, v));
        }
    }
    kept
}

/// The ridge least-squares (P0, η, w) for an AP at `ap`, and its penalised misfit.
fn fit_at(
    ap: Point,
    heard: &[(Point, f64)],
    lost: &[(Point, f64)],
    floor_dbm: f64,
    footprints: &[Footprint],
    cfg: &PathLossConfig,
) -> (ApHypothesis, f64) {
    let feature = |p: Point| {
        let d = dist2(ap, p).sqrt().max(MIN_DISTANCE_M);
        (
            10.0 * d.log10(),
            f64::from(walls_crossed(footprints, ap, p)),
        )
    };
    let feats: Vec<(f64, f64, f64)> = heard
        .iter()
        .map(|(p, y)| {
            let (l, w) = feature(*p);
            (l, w, *y)
        })
        .collect();
    // Priors as pseudo-observations in the residual's units.
    let r2 = cfg.residual_db * cfg.residual_db;
    let lam_eta = r2 / (cfg.eta_prior[1] * cfg.eta_prior[1]);
    let lam_wall = r2 / (cfg.wall_prior_db[1] * cfg.wall_prior_db[1]);
    // Normal equations for θ = (P0, η, w) with x = (1, -L, -n).
    let mut a = [[0.0; 3]; 3];
    let mut b = [0.0; 3];
    for &(l, w, y) in &feats {
        let x = [1.0, -l, -w];
        for r in 0..3 {
            for c in 0..3 {
                a[r][c] += x[r] * x[c];
            }
            b[r] += x[r] * y;
        }
    }
    a[1][1] += lam_eta;
    b[1] += lam_eta * cfg.eta_prior[0];
    a[2][2] += lam_wall;
    b[2] += lam_wall * cfg.wall_prior_db[0];
    let theta = solve3(a, b).unwrap_or([f64::NAN, cfg.eta_prior[0], cfg.wall_prior_db[0]]);
    let eta = theta[1].clamp(cfg.eta_range[0], cfg.eta_range[1]);
    let wall_db = theta[2].clamp(cfg.wall_range_db[0], cfg.wall_range_db[1]);
    // P0 again for the clamped η and w (the same as the solution's when nothing was clamped).
    let p0_dbm = feats
        .iter()
        .map(|(l, w, y)| y + eta * l + wall_db * w)
        .sum::<f64>()
        / feats.len().max(1) as f64;
    let h = ApHypothesis {
        ap,
        p0_dbm,
        eta,
        wall_db,
        weight: 0.0,
    };
    let mut sse: f64 = feats
        .iter()
        .map(|(l, w, y)| {
            let e = y - (p0_dbm - eta * l - wall_db * w);
            e * e
        })
        .sum();
    // A lost link says only that the RSS was below the floor.
    for (p, _) in lost {
        let over = h.mean(footprints, *p) - floor_dbm;
        if over > 0.0 {
            sse += over * over;
        }
    }
    sse += lam_eta * (eta - cfg.eta_prior[0]).powi(2)
        + lam_wall * (wall_db - cfg.wall_prior_db[0]).powi(2);
    (h, sse)
}

/// Solves the 3 × 3 system by Gaussian elimination with partial pivoting.
fn solve3(mut a: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    for col in 0..3 {
        let piv = (col..3).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() < 1e-12 {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for r in col + 1..3 {
            let f = a[r][col] / a[col][col];
            let pivot_row = a[col];
            for (x, p) in a[r].iter_mut().zip(pivot_row).skip(col) {
                *x -= f * p;
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0; 3];
    for r in (0..3).rev() {
        let s: f64 = (r + 1..3).map(|c| a[r][c] * x[c]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    Some(x)
}

/// The extrapolating map of one AP: the path-loss mixture fitted to `log` (every reading of the
/// AP, or an even subsample) as the mean, a GRF on the residuals at `points`/`values` (the
/// layer's training set; hyperparameters optimised on them, starting from `residual_start`),
/// on a grid over `bounds`. `prior_var` is the variance that means "nothing known" (the plain
/// layer's σ_c²); no cell reports more.
pub struct ExtrapolatedMap {
    /// The map the planner queries.
    pub map: RadioMap,
    /// The fitted mean model.
    pub model: PathLossModel,
    /// The residual GRF's hyperparameters.
    pub residual_hyper: Hyper,
}

impl ExtrapolatedMap {
    /// Builds the map; None when the model cannot be fitted yet.
    #[allow(clippy::too_many_arguments)]
    pub fn build(
        log: &[(Point, f64)],
        points: &[Point],
        values: &[f64],
        floor_dbm: f64,
        footprints: &[Footprint],
        bounds: [Point; 2],
        cfg: &PathLossConfig,
        residual_start: Hyper,
        optimiser: &OptimiserConfig,
        prior_var: f64,
    ) -> Option<Self> {
        let samples: Vec<(Point, f64)> =
            points.iter().copied().zip(values.iter().copied()).collect();
        let model = PathLossModel::fit(log, floor_dbm, footprints, bounds, cfg)?;
        // Residuals where the model is wrong: every heard reading, and a lost one only where
        // the model predicts coverage (elsewhere the floor is no information).
        let (mut xs, mut rs) = (Vec::new(), Vec::new());
        for (p, v) in &samples {
            let (m, _) = model.predict(footprints, *p);
            let lost = *v <= floor_dbm + FLOOR_MARGIN_DB;
            if !lost || m > floor_dbm {
                xs.push(*p);
                rs.push(v - m);
            }
        }
        let mut opt = *optimiser;
        opt.bounds.sigma_c_db[0] = cfg.residual_min_sigma_c_db;
        opt.bounds.sigma_w_m[1] = cfg.residual_max_sigma_w_m.max(opt.bounds.sigma_w_m[0]);
        let start = Hyper {
            mean_dbm: 0.0,
            sigma_c_db: residual_start.sigma_c_db.max(cfg.residual_min_sigma_c_db),
            sigma_w_m: residual_start
                .sigma_w_m
                .clamp(opt.bounds.sigma_w_m[0], opt.bounds.sigma_w_m[1]),
            ..residual_start
        };
        let hyper = optimise(&xs, &rs, &start, &opt).map_or(start, |r| r.hyper);
        let grf = Grf::with_samples(hyper, &xs, &rs).ok()?;
        let cell = cfg.map_cell_m;
        let nx = ((bounds[1][0] - bounds[0][0]) / cell).round().max(2.0) as usize;
        let ny = ((bounds[1][1] - bounds[0][1]) / cell).round().max(2.0) as usize;
        let h = 0.5 * (bounds[1][0] - bounds[0][0]) / nx as f64;
        let v = 0.5 * (bounds[1][1] - bounds[0][1]) / ny as f64;
        let grid = GridSpec::covering(
            [bounds[0][0] + h, bounds[0][1] + v],
            [bounds[1][0] - h, bounds[1][1] - v],
            nx,
            ny,
        );
        let centres: Vec<Point> = grid.centers().collect();
        let residual = grf.predict_many(&centres);
        let (mean, var): (Vec<f64>, Vec<f64>) = centres
            .iter()
            .zip(&residual)
            .map(|(c, Prediction { mean_dbm, var_db2 })| {
                let (m, mv) = model.predict(footprints, *c);
                (m + mean_dbm, (mv + var_db2).min(prior_var))
            })
            .unzip();
        let map = RadioMap::from_parts(grid, mean, var, prior_var)?;
        Some(Self {
            map,
            model,
            residual_hyper: hyper,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn building() -> Vec<Footprint> {
        vec![Footprint {
            min: [14.0, 8.0],
            max: [26.0, 20.0],
        }]
    }

    #[test]
    fn walls_are_counted_along_the_ray() {
        let b = building();
        assert_eq!(walls_crossed(&b, [10.0, 14.0], [30.0, 14.0]), 2);
        assert_eq!(walls_crossed(&b, [10.0, 14.0], [20.0, 14.0]), 1);
        assert_eq!(walls_crossed(&b, [10.0, 25.0], [30.0, 25.0]), 0);
    }

    /// Readings of a known AP (behind the building from part of the loop), with noise: the
    /// mixture must place the AP near the truth and predict the far side within a few dB.
    #[test]
    fn the_model_locates_the_ap_and_extrapolates_behind_the_building() {
        let (ap, p0, eta, wall) = ([20.0, 28.5], -32.0, 3.1, 11.0);
        let b = building();
        let truth = |p: Point| {
            let d = dist2(ap, p).sqrt().max(0.5);
            p0 - 10.0 * eta * d.log10() - wall * f64::from(walls_crossed(&b, ap, p))
        };
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        // A drive along the west and north sides: direct and shadowed readings.
        let mut samples = Vec::new();
        for k in 0..120 {
            let t = k as f64 / 119.0;
            let p = if t < 0.5 {
                [8.0, 2.0 + 40.0 * t]
            } else {
                [8.0 + 40.0 * (t - 0.5), 22.0]
            };
            let noise: f64 = rng.random_range(-3.0..3.0);
            samples.push((p, truth(p) + noise));
        }
        let bounds = [[0.0, 0.0], [40.0, 30.0]];
        let m = PathLossModel::fit(&samples, -95.0, &b, bounds, &PathLossConfig::default())
            .expect("enough samples");
        let a = m.mean_ap();
        assert!(dist2(a, ap).sqrt() < 4.0, "AP estimate {a:?}");
        // South-east of the building, never visited: two walls in the way.
        for p in [[30.0, 4.0], [24.0, 4.0]] {
            let (mean, _) = m.predict(&b, p);
            assert!(
                (mean - truth(p)).abs() < 6.0,
                "{p:?}: {mean} vs {}",
                truth(p)
            );
        }
    }

    #[test]
    fn few_samples_give_no_model_and_an_unlocated_ap_an_uncertain_one() {
        let b = building();
        let cfg = PathLossConfig::default();
        let bounds = [[0.0, 0.0], [40.0, 30.0]];
        let few: Vec<(Point, f64)> = (0..5).map(|k| ([k as f64, 0.0], -60.0)).collect();
        assert!(PathLossModel::fit(&few, -95.0, &b, bounds, &cfg).is_none());
        // A tight loop of flat readings cannot say where the AP is: the far field is uncertain.
        let flat: Vec<(Point, f64)> = (0..40)
            .map(|k| {
                let a = k as f64 * 0.157;
                (
                    [5.0 + 2.0 * a.cos(), 15.0 + 2.0 * a.sin()],
                    -60.0 + (k % 3) as f64,
                )
            })
            .collect();
        let m = PathLossModel::fit(&flat, -95.0, &b, bounds, &cfg).expect("fitted");
        let (_, near_var) = m.predict(&b, [5.0, 15.0]);
        let (_, far_var) = m.predict(&b, [35.0, 25.0]);
        assert!(
            far_var > 4.0 * near_var.max(0.25),
            "near {near_var}, far {far_var}"
        );
    }

    #[test]
    fn solve3_solves_and_refuses_singular_systems() {
        let x = solve3(
            [[2.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 4.0]],
            [3.0, 5.0, 5.0],
        )
        .expect("regular");
        for (v, want) in x.iter().zip([1.0, 1.0, 1.0]) {
            assert!((v - want).abs() < 1e-12);
        }
        assert!(
            solve3(
                [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]],
                [1.0, 2.0, 3.0]
            )
            .is_none()
        );
    }
}
