//! The figures of annex C §3.4: DoA error, and the confusion counts of sign(<g, v>) (table 1).

use serde::{Deserialize, Serialize};

/// True/false positives/negatives of "the RSS rises" predictions.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Confusion {
    /// Predicted rise, rose.
    pub tp: u64,
    /// Predicted fall, fell.
    pub tn: u64,
    /// Predicted rise, fell.
    pub fp: u64,
    /// Predicted fall, rose.
    pub fn_: u64,
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a as f64 / b as f64
    }
}

impl Confusion {
    /// Counts one prediction against what happened.
    pub fn add(&mut self, predicted_rise: bool, rose: bool) {
        match (predicted_rise, rose) {
            (true, true) => self.tp += 1,
            (false, false) => self.tn += 1,
            (true, false) => self.fp += 1,
            (false, true) => self.fn_ += 1,
        }
    }

    /// TP / (TP + FN).
    pub fn sensitivity(&self) -> f64 {
        ratio(self.tp, self.tp + self.fn_)
    }

    /// TN / (FP + TN).
    pub fn specificity(&self) -> f64 {
        ratio(self.tn, self.fp + self.tn)
    }

    /// TP / (TP + FP).
    pub fn precision(&self) -> f64 {
        ratio(self.tp, self.tp + self.fp)
    }

    /// (TP + TN) / all.
    pub fn accuracy(&self) -> f64 {
        ratio(self.tp + self.tn, self.tp + self.tn + self.fp + self.fn_)
    }
}

/// One estimator's figures over an evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Figures {
    /// Mean |DoA - direction of the true local-mean gradient at the robot centre|, rad, over valid epochs.
    pub mean_abs_doa_error_rad: f64,
    /// Median of the same, rad.
    pub median_abs_doa_error_rad: f64,
    /// Share of sample epochs with a valid estimate.
    pub valid_fraction: f64,
    /// Mean confidence over valid epochs.
    pub mean_confidence: f64,
    /// Sensitivity of sign(<g, v>) against sign(dR_C/dt) of the filtered centre adapter.
    pub sensitivity: f64,
    /// Specificity, same comparison.
    pub specificity: f64,
    /// Precision, same comparison.
    pub precision: f64,
    /// Accuracy, same comparison.
    pub accuracy: f64,
    /// Sensitivity of sign(<g, v>) against the sign of the true local-mean change.
    pub sensitivity_true: f64,
    /// Specificity, against the truth.
    pub specificity_true: f64,
    /// Precision, against the truth.
    pub precision_true: f64,
    /// Accuracy, against the truth.
    pub accuracy_true: f64,
    /// Sample epochs scored.
    pub epochs: u64,
}

/// Accumulates one estimator's figures.
#[derive(Debug, Clone, Default)]
pub struct Tally {
    errors: Vec<f64>,
    confidence_sum: f64,
    epochs: u64,
    observed: Confusion,
    truth: Confusion,
}

impl Tally {
    /// Counts one sample epoch; `error` is `None` when the estimate was not valid.
    pub fn epoch(&mut self, error: Option<(f64, f64)>) {
        self.epochs += 1;
        if let Some((e, c)) = error {
            self.errors.push(e);
            self.confidence_sum += c;
        }
    }

    /// Counts one sign prediction against the filtered centre adapter and against the truth.
    pub fn sign(&mut self, predicted_rise: bool, observed_rise: Option<bool>, true_rise: bool) {
        if let Some(o) = observed_rise {
            self.observed.add(predicted_rise, o);
        }
        self.truth.add(predicted_rise, true_rise);
    }

    /// The figures so far.
    pub fn figures(&self) -> Figures {
        let n = self.errors.len();
        let mut sorted = self.errors.clone();
        sorted.sort_by(f64::total_cmp);
        Figures {
            mean_abs_doa_error_rad: if n == 0 {
                f64::NAN
            } else {
                self.errors.iter().sum::<f64>() / n as f64
            },
            median_abs_doa_error_rad: if n == 0 { f64::NAN } else { sorted[n / 2] },
            valid_fraction: ratio(n as u64, self.epochs),
            mean_confidence: if n == 0 {
                f64::NAN
            } else {
                self.confidence_sum / n as f64
            },
            sensitivity: self.observed.sensitivity(),
            specificity: self.observed.specificity(),
            precision: self.observed.precision(),
            accuracy: self.observed.accuracy(),
            sensitivity_true: self.truth.sensitivity(),
            specificity_true: self.truth.specificity(),
            precision_true: self.truth.precision(),
            accuracy_true: self.truth.accuracy(),
            epochs: self.epochs,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_1_ratios() {
        let mut c = Confusion::default();
        for _ in 0..3 {
            c.add(true, true);
        }
        c.add(true, false);
        c.add(false, true);
        for _ in 0..5 {
            c.add(false, false);
        }
        assert_eq!(c.sensitivity(), 0.75);
        assert!((c.specificity() - 5.0 / 6.0).abs() < 1e-12);
        assert_eq!(c.precision(), 0.75);
        assert_eq!(c.accuracy(), 0.8);
        assert!(Confusion::default().accuracy().is_nan());
    }
}
