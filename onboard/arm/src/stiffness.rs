//! Online estimate of the contact stiffness K in f = K (s − s₀) (f the normal force, s the tool's
//! position along the approach vector), by exponentially weighted least squares on the
//! samples in contact. The controller never knows the surface's true stiffness: it starts
//! from a prior and follows the estimate.
//!
//! Only samples that move (|s − s̄| beyond the position noise) inform the slope; at rest the
//! estimate is kept, so a settled contact does not drift on noise.

/// The estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StiffnessEstimator {
    prior: f64,
    min: f64,
    max: f64,
    forget: f64,
    w: f64,
    s: f64,
    f: f64,
    ss: f64,
    sf: f64,
    estimate: f64,
    samples: u32,
}

impl StiffnessEstimator {
    /// An estimator starting at `prior` N/m, kept within `[min, max]`; `forget` in (0, 1] is
    /// the weight the past keeps per sample.
    pub fn new(prior: f64, min: f64, max: f64, forget: f64) -> Self {
        Self {
            prior,
            min,
            max,
            forget,
            w: 0.0,
            s: 0.0,
            f: 0.0,
            ss: 0.0,
            sf: 0.0,
            estimate: prior,
            samples: 0,
        }
    }

    /// Forgets every sample (contact lost).
    pub fn reset(&mut self) {
        *self = Self::new(self.prior, self.min, self.max, self.forget);
    }

    /// Adds a sample in contact: position `s` m along the approach, normal force `f` N.
    pub fn add(&mut self, s: f64, f: f64) {
        if !(s.is_finite() && f.is_finite()) {
            return;
        }
        let l = self.forget;
        self.w = l * self.w + 1.0;
        self.s = l * self.s + s;
        self.f = l * self.f + f;
        self.ss = l * self.ss + s * s;
        self.sf = l * self.sf + s * f;
        self.samples += 1;
        let var = self.ss - self.s * self.s / self.w;
        let cov = self.sf - self.s * self.f / self.w;
        // 3 samples and 0.1 mm of spread (weighted) before the slope says anything.
        if self.samples >= 3 && var > 1e-8 * self.w {
            let k = cov / var;
            if k.is_finite() && k > 0.0 {
                self.estimate = k.clamp(self.min, self.max);
            }
        }
    }

    /// The current estimate, N/m.
    pub fn estimate(&self) -> f64 {
        self.estimate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_slope_of_a_ramp() {
        for k in [500.0, 3000.0, 20_000.0] {
            let mut e = StiffnessEstimator::new(5000.0, 100.0, 1e5, 0.98);
            for i in 0..50 {
                let s = 0.1 + i as f64 * 1e-5;
                e.add(s, k * (s - 0.1));
            }
            assert!((e.estimate() - k).abs() < 1e-6 * k, "{k}: {}", e.estimate());
        }
    }

    #[test]
    fn keeps_the_prior_without_motion() {
        let mut e = StiffnessEstimator::new(5000.0, 100.0, 1e5, 0.98);
        for _ in 0..50 {
            e.add(0.1, 5.0);
        }
        assert_eq!(e.estimate(), 5000.0);
    }
}
