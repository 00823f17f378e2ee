//! Per-adapter gain offsets from turns on the spot, fitted against the centre (link) adapter.
//!
//! The robot file gives each antenna's nominal pattern; a real unit differs by a cable, connector
//! or unit-to-unit offset nobody measured. While the robot turns on the spot the local field is
//! fixed in the world and the centre adapter stays where it is, so each corner `j` reads
//! `r_j - r_c = G_j(phi - psi_j) - G_c + o_j - o_c + noise` with `phi` the (unknown) arrival
//! bearing and `psi_j` the corner's boresight, which sweeps with the turn. For every trial
//! bearing on a grid the best offsets are the mean residuals; the bearing with the smallest
//! residual spread wins and its offsets are this turn's estimates. Turns are pooled, weighted by
//! their samples, so that fading (the corners move through it, the centre does not) averages out.
//! The centre's own offset is not observable this way and is taken as 0: a common offset shifts
//! the level, not the gradient, and the online path-loss fit absorbs it.
//!
//! Fixed-size state (sized by [`MAX_ADAPTERS`] and [`CAL_BEARINGS`]); no allocation, no panics.

use core::f64::consts::{PI, TAU};

use hal::wifi::MAX_ADAPTERS;

use crate::pattern::GainTable;
use hal::angle::wrap as wrap_pi;

/// Trial bearings of a turn's fit (our choice: 10 degree steps, as the world fit's coarse grid).
pub const CAL_BEARINGS: usize = 36;

/// Tuning of the calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct CalibrationConfig {
    /// Whether turns on the spot calibrate the adapters' gain offsets.
    pub enabled: bool,
    /// Below this speed the robot is on the spot, m/s (our choice: 0.03 m/s).
    pub max_speed_mps: f64,
    /// A turn ends when the centre has moved this far from where it began, m (our choice:
    /// 0.15 m, a little over a wavelength: the centre's fading is still one realisation).
    pub max_drift_m: f64,
    /// Smallest rotation of a turn that counts, rad (our choice: 1.5 rad; the follower's turns
    /// in place before a leg behind it are about 2 rad).
    pub min_turn_rad: f64,
    /// Fewest paired samples of every heard corner in a turn that counts (our choice: 8).
    pub min_samples: u16,
    /// Largest offset believed, dB (our choice: 10 dB; beyond it the adapter is broken).
    pub max_offset_db: f64,
    /// Arc a corner sweeps per independent fading sample, m (our choice: 0.05 m, 0.4 lambda at
    /// 2.4 GHz, the first zero of the fading's spatial correlation J0(2 pi d / lambda)): samples
    /// closer along the arc repeat the same fade and count as one.
    pub decorrelation_m: f64,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            max_speed_mps: 0.03,
            max_drift_m: 0.15,
            min_turn_rad: 1.5,
            min_samples: 8,
            max_offset_db: 10.0,
            decorrelation_m: 0.05,
        }
    }
}

/// One turn in progress.
#[derive(Debug, Clone, Copy)]
struct Turn {
    origin: [f64; 2],
    last_yaw: f64,
    rotation: f64,
    sum: [[f64; MAX_ADAPTERS]; CAL_BEARINGS],
    sum_sq: [[f64; MAX_ADAPTERS]; CAL_BEARINGS],
    count: [u32; MAX_ADAPTERS],
}

impl Turn {
    fn new(origin: [f64; 2], yaw: f64) -> Self {
        Self {
            origin,
            last_yaw: yaw,
            rotation: 0.0,
            sum: [[0.0; MAX_ADAPTERS]; CAL_BEARINGS],
            sum_sq: [[0.0; MAX_ADAPTERS]; CAL_BEARINGS],
            count: [0; MAX_ADAPTERS],
        }
    }
}

/// The gain-offset calibration of one adapter set.
#[derive(Debug, Clone)]
pub struct Calibration {
    cfg: CalibrationConfig,
    n: usize,
    centre: Option<usize>,
    tables: [GainTable; MAX_ADAPTERS],
    boresights: [f64; MAX_ADAPTERS],
    /// Robot-frame offsets of the adapters from the centre, m.
    offsets_m: [[f64; 2]; MAX_ADAPTERS],
    turn: Option<Turn>,
    pooled: [f64; MAX_ADAPTERS],
    weight: [f64; MAX_ADAPTERS],
    offsets: [f64; MAX_ADAPTERS],
    turns: u16,
    /// The AP's position (odometry frame) once located: a turn then needs no bearing search.
    ap_hint: Option<[f64; 2]>,
    /// True once the pool holds only turns fitted with a located AP.
    anchored: bool,
}

impl Calibration {
    /// A calibration of `n` adapters with patterns `tables` and robot-frame boresights; `centre`
    /// is the reference adapter (without one nothing is calibrated).
    pub fn new(
        cfg: CalibrationConfig,
        n: usize,
        centre: Option<usize>,
        tables: [GainTable; MAX_ADAPTERS],
        boresights: [f64; MAX_ADAPTERS],
        offsets_m: [[f64; 2]; MAX_ADAPTERS],
    ) -> Self {
        Self {
            cfg,
            n: n.min(MAX_ADAPTERS),
            centre,
            tables,
            boresights,
            offsets_m,
            turn: None,
            pooled: [0.0; MAX_ADAPTERS],
            weight: [0.0; MAX_ADAPTERS],
            offsets: [0.0; MAX_ADAPTERS],
            turns: 0,
            ap_hint: None,
            anchored: false,
        }
    }

    /// Where the AP is, odometry frame, once the path-loss estimate has located it: later turns
    /// take their bearing from it instead of searching (a 2 rad turn through fading leaves the
    /// search a few degrees to choose from wrongly), and replace the searched turns in the pool.
    pub fn set_ap_hint(&mut self, ap: Option<[f64; 2]>) {
        self.ap_hint = ap.filter(|p| p[0].is_finite() && p[1].is_finite());
    }

    /// Each adapter's estimated gain offset, dB (true gain less the nominal pattern's, relative to
    /// the centre adapter); 0 until a turn has been fitted.
    pub fn offsets_db(&self) -> &[f64; MAX_ADAPTERS] {
        &self.offsets
    }

    /// Turns fitted so far.
    pub fn turns(&self) -> u16 {
        self.turns
    }

    /// Forgets every turn (a new robot, not a new AP: the offsets belong to the adapters).
    pub fn reset(&mut self) {
        self.turn = None;
        self.pooled = [0.0; MAX_ADAPTERS];
        self.weight = [0.0; MAX_ADAPTERS];
        self.offsets = [0.0; MAX_ADAPTERS];
        self.turns = 0;
        self.anchored = false;
    }

    /// Drops the turn in progress without fitting it (the AP changed under it).
    pub fn abandon_turn(&mut self) {
        self.turn = None;
    }

    /// One cycle at pose `[x, y, yaw]` (odometry frame) moving at `speed_mps`, with this cycle's
    /// new raw samples (NaN where none) and the world fit's latest gradient (odometry frame,
    /// dB/m), if any: a partial turn leaves each corner's mean position off the centre, and the
    /// gradient across that offset would otherwise pass for a gain offset.
    pub fn observe(
        &mut self,
        pose: [f64; 3],
        speed_mps: f64,
        raw: &[f64; MAX_ADAPTERS],
        gradient: Option<[f64; 2]>,
    ) {
        if !self.cfg.enabled {
            return;
        }
        let Some(c) = self.centre.filter(|&c| c < self.n) else {
            return;
        };
        let still = libm::fabs(speed_mps) <= self.cfg.max_speed_mps;
        let ended = match &self.turn {
            Some(t) => {
                !still
                    || libm::hypot(pose[0] - t.origin[0], pose[1] - t.origin[1])
                        > self.cfg.max_drift_m
            }
            None => false,
        };
        if ended {
            self.close();
        }
        if !still {
            return;
        }
        let turn = self
            .turn
            .get_or_insert_with(|| Turn::new([pose[0], pose[1]], pose[2]));
        turn.rotation += libm::fabs(wrap_pi(pose[2] - turn.last_yaw));
        turn.last_yaw = pose[2];
        let rc = raw[c];
        if !rc.is_finite() {
            return;
        }
        let g = gradient.filter(|g| g[0].is_finite() && g[1].is_finite());
        let (sy, cy) = libm::sincos(pose[2]);
        let mut slope = [0.0; MAX_ADAPTERS];
        if let Some(g) = g {
            for (j, s) in slope.iter_mut().enumerate().take(self.n) {
                let [mx, my] = self.offsets_m[j];
                let [cx, cy0] = self.offsets_m[c];
                let (dx, dy) = (mx - cx, my - cy0);
                *s = g[0] * (cy * dx - sy * dy) + g[1] * (sy * dx + cy * dy);
            }
        }
        for k in 0..CAL_BEARINGS {
            // Trial bearing in the odometry frame; each antenna sees it off its own boresight.
            let phi = -PI + TAU * k as f64 / CAL_BEARINGS as f64;
            let centre = rc - self.tables[c].gain_db(phi - pose[2] - self.boresights[c]);
            for j in (0..self.n).filter(|&j| j != c) {
                let r = raw[j];
                if !r.is_finite() {
                    continue;
                }
                let e = r
                    - self.tables[j].gain_db(phi - pose[2] - self.boresights[j])
                    - centre
                    - slope[j];
                turn.sum[k][j] += e;
                turn.sum_sq[k][j] += e * e;
            }
        }
        for j in (0..self.n).filter(|&j| j != c) {
            if raw[j].is_finite() {
                turn.count[j] = turn.count[j].saturating_add(1);
            }
        }
    }

    /// Fits the turn in progress (when it turned far enough) and pools its offsets.
    fn close(&mut self) {
        let Some(t) = self.turn.take() else {
            return;
        };
        let Some(c) = self.centre else {
            return;
        };
        let min = u32::from(self.cfg.min_samples);
        let used = |j: usize| j != c && j < self.n && t.count[j] >= min;
        if t.rotation < self.cfg.min_turn_rad || !(0..self.n).any(used) {
            return;
        }
        // The bearing: toward the located AP (interpolated between the grid's two nearest
        // bearings), or the grid's best fit.
        let step = TAU / CAL_BEARINGS as f64;
        let (k0, k1, f) = match self.ap_hint {
            Some(ap) => {
                let phi = libm::atan2(ap[1] - t.origin[1], ap[0] - t.origin[0]);
                let u = (wrap_pi(phi) + PI) / step;
                let k0 = (libm::floor(u) as usize).min(CAL_BEARINGS - 1);
                (k0, (k0 + 1) % CAL_BEARINGS, u - libm::floor(u))
            }
            None => {
                let (mut best_k, mut best_cost) = (0, f64::INFINITY);
                for k in 0..CAL_BEARINGS {
                    let mut cost = 0.0;
                    for j in (0..self.n).filter(|&j| used(j)) {
                        let n = f64::from(t.count[j]);
                        cost += t.sum_sq[k][j] - t.sum[k][j] * t.sum[k][j] / n;
                    }
                    if cost < best_cost {
                        (best_k, best_cost) = (k, cost);
                    }
                }
                if !best_cost.is_finite() {
                    return;
                }
                (best_k, best_k, 0.0)
            }
        };
        let anchored = self.ap_hint.is_some();
        if anchored && !self.anchored {
            // The first turn with a located AP: the searched turns before it leave the pool.
            self.pooled = [0.0; MAX_ADAPTERS];
            self.weight = [0.0; MAX_ADAPTERS];
            self.offsets = [0.0; MAX_ADAPTERS];
            self.anchored = true;
        } else if !anchored && self.anchored {
            return;
        }
        for j in (0..self.n).filter(|&j| used(j)) {
            let n = f64::from(t.count[j]);
            let sum = (1.0 - f) * t.sum[k0][j] + f * t.sum[k1][j];
            let sum_sq = (1.0 - f) * t.sum_sq[k0][j] + f * t.sum_sq[k1][j];
            let o = sum / n;
            let [mx, my] = self.offsets_m[j];
            let arc = libm::hypot(mx, my) * t.rotation;
            let independent = (arc / self.cfg.decorrelation_m).clamp(1.0, n);
            // Each turn weighs by its samples over their spread about the offset: a turn through
            // deep (out of sight) fading says less than one in line of sight.
            let var = (sum_sq / n - o * o).max(0.25);
            if !(o.is_finite() && libm::fabs(o) <= self.cfg.max_offset_db && var.is_finite()) {
                continue;
            }
            self.pooled[j] += independent * o / var;
            self.weight[j] += independent / var;
        }
        self.shrink();
        self.turns = self.turns.saturating_add(1);
    }

    /// The offsets applied: each corner's pooled estimate, its deviation from the corners' mean
    /// shrunk by how much of the corners' spread its own uncertainty explains (empirical Bayes:
    /// the spread of the true offsets is learned from the estimates themselves, not assumed). One
    /// turn through deep fading then moves the offsets little unless they really differ; the
    /// common part is kept whole (it shifts the level, not the gradient).
    fn shrink(&mut self) {
        let c = self.centre.unwrap_or(usize::MAX);
        let (mut k, mut sum) = (0.0, 0.0);
        for j in (0..self.n).filter(|&j| j != c && self.weight[j] > 0.0) {
            sum += self.pooled[j] / self.weight[j];
            k += 1.0;
        }
        if k < 1.0 {
            return;
        }
        let mean = sum / k;
        let (mut spread, mut noise) = (0.0, 0.0);
        for j in (0..self.n).filter(|&j| j != c && self.weight[j] > 0.0) {
            let d = self.pooled[j] / self.weight[j] - mean;
            spread += d * d;
            noise += 1.0 / self.weight[j];
        }
        // Variance of the true offsets about their mean: the estimates' spread less their noise.
        let tau2 = if k > 1.0 {
            (spread / (k - 1.0) - noise / k).max(0.0)
        } else {
            0.0
        };
        for j in (0..self.n).filter(|&j| j != c && self.weight[j] > 0.0) {
            let est = self.pooled[j] / self.weight[j];
            let var = 1.0 / self.weight[j];
            let keep = if tau2 + var > 0.0 {
                tau2 / (tau2 + var)
            } else {
                0.0
            };
            self.offsets[j] = mean + keep * (est - mean);
        }
    }

    /// The pooled estimate of adapter `j` before shrinkage, dB (for tests and telemetry).
    pub fn pooled_db(&self, j: usize) -> Option<f64> {
        (j < self.n && self.weight[j] > 0.0).then(|| self.pooled[j] / self.weight[j])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::ugv_default_adapters;

    fn calibration() -> Calibration {
        let adapters = ugv_default_adapters();
        let omni = GainTable::new(&crate::pattern::AntennaPattern::Omni { gain_dbi: 0.0 });
        let mut tables = [omni; MAX_ADAPTERS];
        let mut bores = [0.0; MAX_ADAPTERS];
        let mut mounts = [[0.0; 2]; MAX_ADAPTERS];
        for (i, a) in adapters.iter().enumerate() {
            tables[i] = GainTable::new(&a.antenna);
            bores[i] = a.boresight_rad;
            mounts[i] = [a.x_m, a.y_m];
        }
        Calibration::new(
            CalibrationConfig::default(),
            5,
            Some(4),
            tables,
            bores,
            mounts,
        )
    }

    /// A synthetic turn on the spot: AP bearing `phi`, level -60 dBm with a 2 dB/m gradient
    /// toward the AP (known to the calibration), the true gains the nominal ones plus `errors`,
    /// and a little deterministic noise.
    fn turn(cal: &mut Calibration, at: [f64; 2], phi: f64, errors: &[f64; 5], turn_rad: f64) {
        let adapters = ugv_default_adapters();
        let g = [2.0 * libm::cos(phi), 2.0 * libm::sin(phi)];
        let steps = 60;
        for s in 0..=steps {
            let yaw = turn_rad * f64::from(s) / f64::from(steps);
            let (sy, cy) = libm::sincos(yaw);
            let mut raw = [f64::NAN; MAX_ADAPTERS];
            for (j, a) in adapters.iter().enumerate() {
                let noise = 0.7 * libm::sin(1.7 * f64::from(s) + j as f64);
                let (dx, dy) = (cy * a.x_m - sy * a.y_m, sy * a.x_m + cy * a.y_m);
                raw[j] = -60.0
                    + g[0] * dx
                    + g[1] * dy
                    + a.antenna.gain_db(phi - yaw - a.boresight_rad)
                    + errors[j]
                    + noise;
            }
            cal.observe([at[0], at[1], yaw], 0.0, &raw, Some(g));
        }
        // Driving off ends the turn.
        cal.observe(
            [at[0] + 0.5, at[1], turn_rad],
            0.3,
            &[f64::NAN; MAX_ADAPTERS],
            None,
        );
    }

    #[test]
    fn a_turn_on_the_spot_recovers_injected_gain_errors_within_1_db() {
        let errors = [2.7, -2.9, 1.4, -0.8, 1.9];
        let mut cal = calibration();
        assert_eq!(cal.offsets_db()[0], 0.0, "nothing before a turn");
        turn(&mut cal, [3.0, 1.0], 0.9, &errors, TAU);
        assert_eq!(cal.turns(), 1);
        assert_offsets_within_1_db(&cal, &errors, "full turn");
        assert_eq!(cal.offsets_db()[4], 0.0);
        // A partial turn (the follower's 2 rad) at another bearing still gets within 1 dB.
        let mut cal = calibration();
        turn(&mut cal, [0.0, 0.0], -2.0, &errors, 2.0);
        assert_offsets_within_1_db(&cal, &errors, "partial turn");
    }

    /// Each corner's offset within 1 dB of its error relative to the centre's (whose own
    /// error is not observable).
    fn assert_offsets_within_1_db(cal: &Calibration, errors: &[f64; 5], what: &str) {
        for j in 0..4 {
            let want = errors[j] - errors[4];
            let got = cal.offsets_db()[j];
            assert!(
                (got - want).abs() < 1.0,
                "{what}, adapter {j}: {got} vs {want}"
            );
        }
    }

    #[test]
    fn a_located_ap_anchors_the_bearing_and_replaces_searched_turns() {
        let errors = [-2.0, 2.5, -1.0, 3.0, 0.5];
        let mut cal = calibration();
        // A searched turn with a wrong-looking pattern (the bearing is off by the data alone)...
        turn(&mut cal, [0.0, 0.0], 0.4, &[3.0, 3.0, -3.0, -3.0, 0.0], 2.0);
        // ...then turns with the AP located at bearing 1.1 rad from the site.
        cal.set_ap_hint(Some([10.0 * libm::cos(1.1), 10.0 * libm::sin(1.1)]));
        turn(&mut cal, [0.0, 0.0], 1.1, &errors, 2.0);
        assert_eq!(cal.turns(), 2);
        assert_offsets_within_1_db(&cal, &errors, "anchored");
    }

    #[test]
    fn offsets_that_do_not_differ_beyond_their_noise_are_not_spread_apart() {
        // No gain errors, but noisy samples: the pooled estimates scatter by their noise and the
        // applied offsets stay closer together than the pooled ones.
        let mut cal = calibration();
        let adapters = ugv_default_adapters();
        for s in 0..=40 {
            let yaw = 2.0 * f64::from(s) / 40.0;
            let mut raw = [f64::NAN; MAX_ADAPTERS];
            for (j, a) in adapters.iter().enumerate() {
                // Deterministic "fading", +-4 dB, different per adapter and step.
                let fade = 4.0 * libm::sin(2.3 * f64::from(s) * (j as f64 + 1.0) + 0.7 * j as f64);
                raw[j] = -70.0 + a.antenna.gain_db(0.5 - yaw - a.boresight_rad) + fade;
            }
            cal.observe([0.0, 0.0, yaw], 0.0, &raw, None);
        }
        cal.observe([1.0, 0.0, 2.0], 0.3, &[f64::NAN; MAX_ADAPTERS], None);
        assert_eq!(cal.turns(), 1);
        let pooled: [f64; 4] = core::array::from_fn(|j| cal.pooled_db(j).expect("pooled"));
        let spread = |v: &[f64]| {
            let m = v.iter().sum::<f64>() / v.len() as f64;
            v.iter().map(|x| (x - m) * (x - m)).sum::<f64>()
        };
        let applied = &cal.offsets_db()[..4];
        assert!(
            spread(applied) <= spread(&pooled) + 1e-12,
            "applied {applied:?} vs pooled {pooled:?}"
        );
    }

    #[test]
    fn short_turns_and_driving_do_not_calibrate() {
        let mut cal = calibration();
        turn(&mut cal, [0.0, 0.0], 0.3, &[3.0, 0.0, 0.0, 0.0, 0.0], 1.0);
        assert_eq!(cal.turns(), 0);
        assert_eq!(cal.offsets_db()[0], 0.0);
        let mut raw = [-60.0; MAX_ADAPTERS];
        raw[0] = -50.0;
        for s in 0..100 {
            cal.observe([0.05 * f64::from(s), 0.0, 0.0], 0.25, &raw, None);
        }
        assert_eq!(cal.turns(), 0);
    }
}
