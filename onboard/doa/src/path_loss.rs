//! Online estimate of the path-loss model the magnitude prior needs: the AP's RSS at 1 m `P0` and
//! the path-loss exponent `eta` (annex B eq. 1), learned from the world fit's own output.
//!
//! The AP is located as the least-squares intersection of the fitted bearing lines (each fit,
//! taken once per `spacing_m` of travel, is a line through the robot along its DoA); the levels
//! the fits found are then regressed on `-10 log10 d` to that point: the slope is `eta`, the
//! intercept `P0`. Until the bearings cross at a clear angle and the distances span enough range
//! there is no estimate and the fit runs without the magnitude prior. Nothing of the simulator's
//! settings is assumed; a weak pull of `eta` toward free space (2) keeps the regression defined
//! when the distances barely vary.
//!
//! Fixed-size state (a ring of [`LEVEL_POINTS`] points); no allocation, no panics.

/// Level points kept for the regression (our choice: 128, one per `spacing_m`, about 60 m of travel).
pub const LEVEL_POINTS: usize = 128;

/// Tuning of the online path-loss estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct PathLossConfig {
    /// Travel between two points of the estimate, m (our choice: 0.5 m, about the fit's decay:
    /// closer points repeat the same fit).
    pub spacing_m: f64,
    /// Points before an estimate is given (our choice: 20, 10 m of travel).
    pub min_points: u16,
    /// Smallest spread of the bearings' directions, as the smaller eigenvalue over the trace of
    /// their normal matrix (our choice: 0.05, bearings about 25 degrees apart on average).
    pub min_bearing_spread: f64,
    /// Points closer to the located AP than this do not measure the exponent, m (our choice:
    /// 1.5 m: nearer, a metre of error in the AP's position is most of the distance).
    pub min_distance_m: f64,
    /// The exponent the estimate is pulled toward while it has few points (2: free space).
    pub eta_anchor: f64,
    /// Weight of that pull, in points of full confidence (our choice: 5).
    pub eta_anchor_weight: f64,
    /// Whether the prior reads the distance from the fitted level through the learned `P0` and
    /// `eta` (as annex B eq. 5 does with known ones) rather than from the located AP.
    pub distance_from_level: bool,
    /// Range the estimated exponent is held in (our choice: 1.5 to 6, corridors to dense clutter).
    pub eta_range: [f64; 2],
    /// Each new bearing line scales the older ones by this (our choice: 0.99, a memory of about
    /// 100 lines, 50 m, against odometry drift).
    pub bearing_forgetting: f64,
}

impl Default for PathLossConfig {
    fn default() -> Self {
        Self {
            spacing_m: 0.5,
            min_points: 20,
            min_bearing_spread: 0.05,
            min_distance_m: 1.5,
            eta_anchor: 2.0,
            eta_anchor_weight: 5.0,
            eta_range: [1.5, 6.0],
            distance_from_level: true,
            bearing_forgetting: 0.99,
        }
    }
}

/// The learned model: `L(d) = p0 - 10 eta log10 d`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathLoss {
    /// RSS at 1 m for a 0 dBi receiver, dBm.
    pub rss_1m_dbm: f64,
    /// Path-loss exponent.
    pub eta: f64,
    /// Where the bearings cross, odometry frame, m.
    pub ap_m: [f64; 2],
}

/// The online estimator.
#[derive(Debug, Clone)]
pub struct PathLossLearner {
    cfg: PathLossConfig,
    /// Normal matrix `sum w n n^T` and right side `sum w n n^T x` of the bearing lines.
    a: [[f64; 2]; 2],
    b: [f64; 2],
    lines: u32,
    /// (x, y, level, gradient x, gradient y, weight) of each point.
    points: [[f64; 6]; LEVEL_POINTS],
    next: usize,
    len: usize,
    last_travel: Option<f64>,
    model: Option<PathLoss>,
}

impl PathLossLearner {
    /// An estimator with no data.
    pub fn new(cfg: PathLossConfig) -> Self {
        Self {
            cfg,
            a: [[0.0; 2]; 2],
            b: [0.0; 2],
            lines: 0,
            points: [[0.0; 6]; LEVEL_POINTS],
            next: 0,
            len: 0,
            last_travel: None,
            model: None,
        }
    }

    /// Forgets everything (a new AP).
    pub fn reset(&mut self) {
        *self = Self::new(self.cfg);
    }

    /// The current model, once the data support one.
    pub fn model(&self) -> Option<PathLoss> {
        self.model
    }

    /// One fit at robot position `at` (odometry frame) after `travel_m` of travel: world-frame
    /// gradient `g` (dB/m), its weight `w` in [0, 1] (the fit's confidence) and the fitted
    /// level, dBm.
    pub fn add(&mut self, travel_m: f64, at: [f64; 2], g: [f64; 2], w: f64, level_dbm: f64) {
        let bearing_rad = libm::atan2(g[1], g[0]);
        let ok = at[0].is_finite()
            && at[1].is_finite()
            && bearing_rad.is_finite()
            && level_dbm.is_finite()
            && w.is_finite()
            && w > 0.0;
        if !ok
            || self
                .last_travel
                .is_some_and(|t| travel_m - t < self.cfg.spacing_m)
        {
            return;
        }
        self.last_travel = Some(travel_m);
        let (s, c) = libm::sincos(bearing_rad);
        let n = [-s, c];
        let f = self.cfg.bearing_forgetting;
        for i in 0..2 {
            self.b[i] *= f;
            for j in 0..2 {
                self.a[i][j] *= f;
            }
        }
        let nx = n[0] * at[0] + n[1] * at[1];
        for i in 0..2 {
            self.b[i] += w * n[i] * nx;
            for j in 0..2 {
                self.a[i][j] += w * n[i] * n[j];
            }
        }
        self.lines = self.lines.saturating_add(1);
        self.points[self.next] = [at[0], at[1], level_dbm, g[0], g[1], w];
        self.next = (self.next + 1) % LEVEL_POINTS;
        self.len = (self.len + 1).min(LEVEL_POINTS);
        self.model = self.solve();
    }

    fn solve(&self) -> Option<PathLoss> {
        if self.len < usize::from(self.cfg.min_points) {
            return None;
        }
        let [[a, b], [_, d]] = self.a;
        let trace = a + d;
        let h = (a - d) / 2.0;
        let min_eig = trace / 2.0 - libm::sqrt(h * h + b * b);
        if !(trace > 0.0 && min_eig / trace >= self.cfg.min_bearing_spread) {
            return None;
        }
        let det = a * d - b * b;
        let ap = [
            (d * self.b[0] - b * self.b[1]) / det,
            (a * self.b[1] - b * self.b[0]) / det,
        ];
        if !(ap[0].is_finite() && ap[1].is_finite()) {
            return None;
        }
        // eta from the gradients along their bearings at the located distances, pulled toward
        // the anchor while there are few points; then P0 from the levels.
        let pts = &self.points[..self.len];
        let dist = |p: &[f64; 6]| libm::hypot(p[0] - ap[0], p[1] - ap[1]);
        let k = self.cfg.eta_anchor_weight;
        let [lo, hi] = self.cfg.eta_range;
        // Least squares of g_a = (10 eta / ln 10) / d through the origin: each point's noise is
        // about the same in dB/m wherever it is, so the near points, whose slope stands well
        // above the shadowing, carry the estimate (a mean of g_a d would weigh the far ones up by
        // d, noise and the bearing search's pull toward a longer gradient with them). The anchor
        // counts as `k` points at 5 m (our choice, mid-range of the evaluation's distances).
        let per = 10.0 / core::f64::consts::LN_10;
        let anchor_inv_d2 = 1.0 / 25.0;
        let (mut sw, mut se) = (k * anchor_inv_d2, k * anchor_inv_d2 * self.cfg.eta_anchor);
        for p in pts.iter().filter(|p| dist(p) >= self.cfg.min_distance_m) {
            // The gradient toward the located AP: shadowing adds to it as often as it takes away,
            // whereas the gradient's own length would grow with the shadowing.
            let d = dist(p);
            let along = (p[3] * (ap[0] - p[0]) + p[4] * (ap[1] - p[1])) / d;
            // A fit far off the path-loss slope (a wall's step, a fading burst) is clipped, not
            // trusted at face value.
            let along = along.clamp(-hi * per / d, 2.0 * hi * per / d);
            let x = 1.0 / d;
            sw += p[5] * x * x;
            se += p[5] * x * along / per;
        }
        let eta = (se / sw).clamp(lo, hi);
        let (mut n, mut sp) = (0.0, 0.0);
        for p in pts {
            sp += p[2] + 10.0 * eta * libm::log10(dist(p).max(0.5));
            n += 1.0;
        }
        let p0 = sp / n;
        (eta.is_finite() && p0.is_finite()).then_some(PathLoss {
            rss_1m_dbm: p0,
            eta,
            ap_m: ap,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fits along a drive past an AP at `ap` with exponent `eta` and RSS at 1 m `p0`: exact
    /// bearings bent by a deterministic wobble, levels with deterministic "shadowing".
    fn drive(eta: f64, p0: f64, ap: [f64; 2]) -> PathLossLearner {
        let mut l = PathLossLearner::new(PathLossConfig::default());
        let mut travel = 0.0;
        let mut last = [-20.0, -2.0];
        for k in 0..320 {
            let t = f64::from(k) * 0.1;
            // An L-shaped drive: east past the AP, then north.
            let at = if t < 20.0 {
                [-20.0 + 2.0 * t, -2.0]
            } else {
                [20.0, -2.0 + 1.5 * (t - 20.0)]
            };
            travel += libm::hypot(at[0] - last[0], at[1] - last[1]);
            last = at;
            let d = libm::hypot(ap[0] - at[0], ap[1] - at[1]);
            let bearing = libm::atan2(ap[1] - at[1], ap[0] - at[0]) + 0.1 * libm::sin(1.3 * t);
            let level = p0 - 10.0 * eta * libm::log10(d) + 2.0 * libm::sin(0.7 * t);
            // The path-loss slope with a zero-mean "shadowing" part.
            let m = 10.0 * eta / (d * core::f64::consts::LN_10) * (1.0 + 0.3 * libm::sin(2.1 * t));
            let g = [m * libm::cos(bearing), m * libm::sin(bearing)];
            l.add(travel, at, g, 0.8, level);
        }
        l
    }

    #[test]
    fn learns_eta_and_p0_on_synthetic_data() {
        for (eta, p0) in [(3.0, -40.0), (2.2, -30.0), (3.8, -50.0)] {
            let l = drive(eta, p0, [1.0, 2.0]);
            let m = l.model().expect("a model after the drive");
            assert!((m.eta - eta).abs() < 0.4, "eta {} vs {eta}", m.eta);
            assert!(
                (m.rss_1m_dbm - p0).abs() < 4.0,
                "p0 {} vs {p0}",
                m.rss_1m_dbm
            );
            let miss = libm::hypot(m.ap_m[0] - 1.0, m.ap_m[1] - 2.0);
            assert!(miss < 1.5, "AP located {miss} m off");
        }
    }

    #[test]
    fn no_model_from_parallel_bearings_or_too_few_points() {
        let mut l = PathLossLearner::new(PathLossConfig::default());
        for k in 0..10 {
            l.add(f64::from(k), [f64::from(k), 0.0], [0.5, 0.8], 1.0, -60.0);
        }
        assert!(l.model().is_none(), "too few points");
        let mut l = PathLossLearner::new(PathLossConfig::default());
        for k in 0..100 {
            // Every bearing the same: the lines never cross.
            l.add(f64::from(k), [f64::from(k), 0.0], [1.0, 0.0], 1.0, -60.0);
        }
        assert!(l.model().is_none(), "parallel bearings");
        l.add(200.0, [f64::NAN, 0.0], [1.0, 0.0], 1.0, -60.0);
        l.reset();
        assert!(l.model().is_none());
    }
}
