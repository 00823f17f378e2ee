//! Tracker of the target object's world position and velocity: a constant-velocity Kalman filter
//! on (x, y, vx, vy) with a Mahalanobis gate.
//!
//! The reference detects frame by frame and names the missing velocity estimate as the cause of
//! its failed picks of objects on a moving platform (§V-E, "could be improved by implementing an
//! object tracking over time"); this is that tracker. Static matrices, no allocation.

use nalgebra::{Matrix2, Matrix2x4, Matrix4, Vector2, Vector4};
use serde::Deserialize;

/// Settings of the tracker.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackerConfig {
    /// Power spectral density of the white-noise acceleration, m²/s³ per axis. Ours: 0.002 (about
    /// 4.5 cm/s of velocity change per second) follows a platform that starts or turns at
    /// 0.1 m/s within a few seconds while averaging centimetre detection noise at 20 Hz.
    pub acceleration_psd: f64,
    /// Velocity standard deviation after a reset, m/s (ours: objects move slower than 0.5 m/s).
    pub initial_velocity_sigma_mps: f64,
    /// Mahalanobis² gate on the 2-D innovation; 13.8 is χ²(2) at 99.9 %.
    pub gate_chi2: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            acceleration_psd: 0.002,
            initial_velocity_sigma_mps: 0.3,
            gate_chi2: 13.8,
        }
    }
}

/// Constant-velocity Kalman filter of one object in the world's x, y.
#[derive(Debug, Clone)]
pub struct ObjectTracker {
    config: TrackerConfig,
    /// (x, y, vx, vy).
    state: Vector4<f64>,
    covariance: Matrix4<f64>,
    initialised: bool,
    since_update_s: f64,
}

const H: Matrix2x4<f64> = Matrix2x4::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);

impl ObjectTracker {
    /// A tracker with no track yet: the first accepted update starts one.
    pub fn new(config: TrackerConfig) -> Self {
        Self {
            config,
            state: Vector4::zeros(),
            covariance: Matrix4::identity(),
            initialised: false,
            since_update_s: 0.0,
        }
    }

    /// True once a track exists (after [`reset`](Self::reset) or the first update).
    pub fn is_initialised(&self) -> bool {
        self.initialised
    }

    /// Starts a track at `position_xy` with zero velocity, the position uncertain by
    /// `position_sigma_m`.
    pub fn reset_with_sigma(&mut self, position_xy: [f64; 2], position_sigma_m: f64) {
        let pv = position_sigma_m * position_sigma_m;
        let vv = self.config.initial_velocity_sigma_mps * self.config.initial_velocity_sigma_mps;
        self.state = Vector4::new(position_xy[0], position_xy[1], 0.0, 0.0);
        self.covariance = Matrix4::from_diagonal(&Vector4::new(pv, pv, vv, vv));
        self.initialised = true;
        self.since_update_s = 0.0;
    }

    /// Starts a track at `position_xy` with zero velocity (position uncertain by 5 cm).
    pub fn reset(&mut self, position_xy: [f64; 2]) {
        self.reset_with_sigma(position_xy, 0.05);
    }

    /// Advances the track by `dt_s` under constant velocity. Non-positive or non-finite steps are
    /// ignored.
    pub fn predict(&mut self, dt_s: f64) {
        if !(dt_s > 0.0 && dt_s.is_finite() && self.initialised) {
            return;
        }
        let f = Matrix4::new(
            1.0, 0.0, dt_s, 0.0, //
            0.0, 1.0, 0.0, dt_s, //
            0.0, 0.0, 1.0, 0.0, //
            0.0, 0.0, 0.0, 1.0,
        );
        // Discrete white-noise acceleration: q·[dt³/3 dt²/2; dt²/2 dt] per axis.
        let q = self.config.acceleration_psd;
        let (a, b, c) = (q * dt_s.powi(3) / 3.0, q * dt_s.powi(2) / 2.0, q * dt_s);
        let qm = Matrix4::new(
            a, 0.0, b, 0.0, //
            0.0, a, 0.0, b, //
            b, 0.0, c, 0.0, //
            0.0, b, 0.0, c,
        );
        self.state = f * self.state;
        self.covariance = f * self.covariance * f.transpose() + qm;
        self.since_update_s += dt_s;
    }

    /// Fuses a measured position; false when the innovation fails the Mahalanobis gate (the
    /// track is unchanged; the caller decides when repeated rejections mean a new object and
    /// calls [`reset`](Self::reset)). The first update of an uninitialised tracker starts it.
    pub fn update(&mut self, position_xy: [f64; 2], measurement_sigma_m: f64) -> bool {
        let valid = measurement_sigma_m > 0.0
            && measurement_sigma_m.is_finite()
            && position_xy.iter().all(|v| v.is_finite());
        if !valid {
            return false;
        }
        if !self.initialised {
            self.reset_with_sigma(position_xy, measurement_sigma_m);
            return true;
        }
        let z = Vector2::from(position_xy);
        let r = Matrix2::from_diagonal_element(measurement_sigma_m * measurement_sigma_m);
        let innovation = z - H * self.state;
        let s = H * self.covariance * H.transpose() + r;
        let Some(s_inv) = s.try_inverse() else {
            return false;
        };
        let d2 = (innovation.transpose() * s_inv * innovation)[(0, 0)];
        if d2 > self.config.gate_chi2 {
            return false;
        }
        let k = self.covariance * H.transpose() * s_inv;
        self.state += k * innovation;
        // Joseph form: stays symmetric positive definite under rounding.
        let i_kh = Matrix4::identity() - k * H;
        self.covariance = i_kh * self.covariance * i_kh.transpose() + k * r * k.transpose();
        self.since_update_s = 0.0;
        true
    }

    /// Estimated world position (x, y), metres.
    pub fn position(&self) -> [f64; 2] {
        [self.state[0], self.state[1]]
    }

    /// Estimated world velocity (vx, vy), m/s.
    pub fn velocity(&self) -> [f64; 2] {
        [self.state[2], self.state[3]]
    }

    /// Standard deviation of the position estimate (√ of the covariance trace of x, y), metres.
    pub fn position_sigma_m(&self) -> f64 {
        (self.covariance[(0, 0)] + self.covariance[(1, 1)]).sqrt()
    }

    /// Time predicted since the last accepted update, seconds.
    pub fn age_s(&self) -> f64 {
        self.since_update_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn gauss(rng: &mut ChaCha8Rng) -> f64 {
        let u1: f64 = 1.0 - rng.random::<f64>();
        let u2: f64 = rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// The target moves at 0.1 m/s with a fast velocity wobble (±1 cm/s at 1 Hz) that the
    /// filter's prior does not model (it assumes white-noise acceleration of PSD 0.002), measured
    /// at 20 Hz with 2 cm noise while the filter is told 3 cm. Ten seeds.
    #[test]
    fn converges_to_a_moving_targets_velocity() {
        let dt = 0.05;
        let heading: f64 = 0.7;
        let mut worst_mean: f64 = 0.0;
        let mut worst_now: f64 = 0.0;
        for seed in 0..10 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut t = ObjectTracker::new(TrackerConfig::default());
            let (mut x, mut y) = (1.0, -0.5);
            let (mut est_sum, mut true_sum) = ([0.0; 2], [0.0; 2]);
            for i in 0..100 {
                let wobble = 0.01 * (i as f64 * 0.3).sin();
                let v_true = [0.1 * heading.cos() + wobble, 0.1 * heading.sin() - wobble];
                x += v_true[0] * dt;
                y += v_true[1] * dt;
                t.predict(dt);
                let z = [x + 0.02 * gauss(&mut rng), y + 0.02 * gauss(&mut rng)];
                assert!(
                    t.update(z, 0.03),
                    "seed {seed} step {i}: an ordinary measurement was gated"
                );
                let v = t.velocity();
                if i >= 80 {
                    // The last second, after 4 s of tracking.
                    for k in 0..2 {
                        est_sum[k] += v[k] / 20.0;
                        true_sum[k] += v_true[k] / 20.0;
                    }
                    let e = ((v[0] - v_true[0]).powi(2) + (v[1] - v_true[1]).powi(2)).sqrt();
                    worst_now = worst_now.max(e);
                }
            }
            let e =
                ((est_sum[0] - true_sum[0]).powi(2) + (est_sum[1] - true_sum[1]).powi(2)).sqrt();
            worst_mean = worst_mean.max(e);
            let p = t.position();
            assert!(
                ((p[0] - x).powi(2) + (p[1] - y).powi(2)).sqrt() < 0.03,
                "seed {seed}: position {p:?} vs {x}, {y}"
            );
        }
        println!(
            "velocity error over the 5th second: worst mean {worst_mean:.4} m/s, worst sample {worst_now:.4} m/s"
        );
        assert!(worst_mean < 0.025, "mean velocity error {worst_mean} m/s");
        assert!(worst_now < 0.05, "velocity error {worst_now} m/s");
    }

    #[test]
    fn rejects_a_one_metre_outlier_and_keeps_the_track() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut t = ObjectTracker::new(TrackerConfig::default());
        for _ in 0..40 {
            t.predict(0.05);
            assert!(t.update([0.02 * gauss(&mut rng), 0.02 * gauss(&mut rng)], 0.03));
        }
        t.predict(0.05);
        let before = t.position();
        assert!(!t.update([1.0, 0.0], 0.03), "1 m outlier accepted");
        assert_eq!(
            t.position(),
            before,
            "a rejected measurement changed the track"
        );
        assert!((t.age_s() - 0.05).abs() < 1e-12);
        assert!(
            t.update([0.01, 0.0], 0.03),
            "an ordinary measurement after the outlier"
        );
    }

    #[test]
    fn the_first_update_starts_the_track_and_bad_input_is_refused() {
        let mut t = ObjectTracker::new(TrackerConfig::default());
        assert!(!t.is_initialised());
        t.predict(0.05);
        assert!(!t.update([f64::NAN, 0.0], 0.03));
        assert!(!t.update([0.0, 0.0], 0.0));
        assert!(t.update([2.0, 3.0], 0.03));
        assert_eq!(t.position(), [2.0, 3.0]);
        assert_eq!(t.velocity(), [0.0, 0.0]);
        t.reset([-1.0, 1.0]);
        assert_eq!(t.position(), [-1.0, 1.0]);
    }
}
