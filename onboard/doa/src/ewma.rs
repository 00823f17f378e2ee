//! Exponentially weighted moving average of one adapter's RSS (annex C eq. 1).

/// `R^f(i) = R^f(i-1) + alpha (R(i) - R^f(i-1))` (annex C eq. 1); the first sample initialises it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ewma {
    alpha: f64,
    value: f64,
    initialised: bool,
}

impl Ewma {
    /// A filter with smoothing parameter `alpha` in (0, 1] (1 passes the input through).
    pub const fn new(alpha: f64) -> Self {
        Self {
            alpha,
            value: 0.0,
            initialised: false,
        }
    }

    /// Feeds one measurement and returns the filtered value; a non-finite input is ignored.
    pub fn update(&mut self, x: f64) -> f64 {
        if x.is_finite() {
            if self.initialised {
                self.value += self.alpha * (x - self.value); // annex C eq. 1
            } else {
                self.value = x;
                self.initialised = true;
            }
        }
        self.value
    }

    /// The filtered value, `None` before the first measurement.
    pub fn value(&self) -> Option<f64> {
        self.initialised.then_some(self.value)
    }

    /// Forgets the history.
    pub fn reset(&mut self) {
        self.initialised = false;
        self.value = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn follows_eq_1_and_ignores_nan() {
        let mut f = Ewma::new(0.25);
        assert_eq!(f.value(), None);
        assert_eq!(f.update(-60.0), -60.0);
        assert_eq!(f.update(-40.0), -55.0);
        assert_eq!(f.update(f64::NAN), -55.0);
        assert_eq!(f.update(-55.0 + 4.0), -54.0);
        f.reset();
        assert_eq!(f.value(), None);
    }
}
