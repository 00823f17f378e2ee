//! The RCAMP step cost (annex B eqs. 11-12) and the hierarchical RSS_min constraint.

use crate::geom::{Point, sample_segment};
use crate::rcamp::{CostConfig, Objective};
use crate::terrain::Terrain;
use crate::wmg::RssField;

/// Side of the coarse grid we sample the field on to find [rss_min, rss_max] when the
/// configuration does not give them (40 × 40 evaluations: cheap, and finer than σ_w).
const RANGE_SAMPLES: usize = 40;

/// Eq. 12 for one search: the normalisations are fixed when the search starts.
pub struct CostModel<'a> {
    terrain: &'a Terrain,
    field: Option<&'a dyn RssField>,
    cfg: CostConfig,
    objective: Objective,
    trav_lo: f64,
    trav_hi: f64,
    rss_lo: f64,
    rss_hi: f64,
    prior_var: f64,
    endpoints: [Option<Point>; 2],
}

impl<'a> CostModel<'a> {
    /// The cost for `objective`; `field` is ignored by the shortest-path baseline.
    pub fn new(
        terrain: &'a Terrain,
        field: &'a dyn RssField,
        cfg: CostConfig,
        objective: Objective,
    ) -> Self {
        let (trav_lo, trav_hi) = terrain.trav_range();
        let field = (objective != Objective::ShortestPath).then_some(field);
        let (rss_lo, rss_hi) = match (cfg.rss_range_dbm, field) {
            (Some([lo, hi]), _) => (lo, hi),
            (None, Some(f)) => sampled_range(terrain, f),
            (None, None) => (0.0, 0.0),
        };
        let prior_var = field.map_or(1.0, |f| f.prior_var());
        Self {
            terrain,
            field,
            cfg,
            objective,
            trav_lo,
            trav_hi,
            rss_lo,
            rss_hi,
            prior_var,
            endpoints: [None, None],
        }
    }

    /// The same cost for a search from `start` to `goal` (for `endpoint_exempt_m`).
    pub fn with_endpoints(mut self, start: Point, goal: Point) -> Self {
        self.endpoints = [Some(start), Some(goal)];
        self
    }

    /// π1(n) = λ_t (trav(n) - trav_min) / (trav_max - trav_min + ε) + 1   // annex B eq. 12
    pub fn pi1(&self, trav: f64) -> f64 {
        self.cfg.lambda_t * (trav - self.trav_lo) / (self.trav_hi - self.trav_lo + self.cfg.epsilon)
            + 1.0
    }

    /// π2(n) = λ_r α_r e^(-t/τ) (rss_max - rss(n)) / (rss_max - rss_min + ε) + 1   // eq. 12
    ///
    /// α_r = 1 - V[f]/σ_c², clamped to [0, 1]: full confidence where the GRF has data, none
    /// where it predicts its prior. rss is clamped to [rss_min, rss_max] so that π2 ∈ [1, 1+λ_r].
    pub fn pi2(&self, p: Point, t: f64) -> f64 {
        let Some(field) = self.field else { return 1.0 };
        if self.objective != Objective::Rcamp {
            return 1.0;
        }
        let pr = field.predict(p);
        if !pr.mean_dbm.is_finite() {
            return 1.0 + self.cfg.lambda_r;
        }
        let alpha = (1.0 - pr.var_db2 / self.prior_var.max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
        let rss = pr.mean_dbm.clamp(self.rss_lo.min(self.rss_hi), self.rss_hi);
        let decay = if self.cfg.tau_s > 0.0 {
            (-t / self.cfg.tau_s).exp()
        } else {
            0.0
        };
        self.cfg.lambda_r * alpha * decay * (self.rss_hi - rss)
            / (self.rss_hi - self.rss_lo + self.cfg.epsilon)
            + 1.0
    }

    /// c(n_i, n_{i+1}) = (d + h) π1 π2   // annex B eq. 12
    pub fn step(&self, from: Point, to: Point, goal: Point, t: f64) -> f64 {
        let d = crate::geom::dist(from, to);
        let h = crate::geom::dist(to, goal);
        let trav = self.terrain.trav(to).unwrap_or(self.trav_hi);
        (d + h) * self.pi1(trav) * self.pi2(to, t)
    }

    /// The RSS the hierarchical constraint compares with RSS_min at `p`: mean minus
    /// `confidence_sigmas` standard deviations.
    pub fn rss_bound(&self, p: Point) -> f64 {
        self.field.map_or(f64::INFINITY, |f| {
            let pr = f.predict(p);
            let b = pr.mean_dbm - self.cfg.confidence_sigmas * pr.var_db2.max(0.0).sqrt();
            if b.is_finite() { b } else { f64::NEG_INFINITY }
        })
    }

    /// True when `p` satisfies the hierarchical constraint (always for other objectives).
    pub fn point_ok(&self, p: Point) -> bool {
        match self.objective {
            Objective::Hierarchical { rss_min_dbm } => {
                let r = self.cfg.endpoint_exempt_m;
                (r > 0.0
                    && self
                        .endpoints
                        .iter()
                        .flatten()
                        .any(|e| crate::geom::dist(*e, p) <= r))
                    || self.rss_bound(p) >= rss_min_dbm
            }
            _ => true,
        }
    }

    /// True when the segment is traversable and, for the hierarchical objective, every check
    /// point along it satisfies RSS ≥ RSS_min.
    pub fn edge_ok(&self, a: Point, b: Point, check_step: f64) -> bool {
        if !self.terrain.segment_free(a, b) {
            return false;
        }
        match self.objective {
            Objective::Hierarchical { .. } => sample_segment(a, b, check_step)
                .skip(1)
                .all(|q| self.point_ok(q)),
            _ => true,
        }
    }
}

/// (min, max) of the field's mean over the traversable map, sampled on a coarse grid.
fn sampled_range(terrain: &Terrain, field: &dyn RssField) -> (f64, f64) {
    let g = terrain.grid();
    let (lo, hi) = (g.origin_m, g.max_corner());
    let mut r = (f64::INFINITY, f64::NEG_INFINITY);
    for j in 0..RANGE_SAMPLES {
        for i in 0..RANGE_SAMPLES {
            let p = [
                lo[0] + (i as f64 + 0.5) / RANGE_SAMPLES as f64 * (hi[0] - lo[0]),
                lo[1] + (j as f64 + 0.5) / RANGE_SAMPLES as f64 * (hi[1] - lo[1]),
            ];
            if !terrain.is_traversable(p) {
                continue;
            }
            let m = field.predict(p).mean_dbm;
            if m.is_finite() {
                r = (r.0.min(m), r.1.max(m));
            }
        }
    }
    if r.0 <= r.1 { r } else { (0.0, 0.0) }
}
