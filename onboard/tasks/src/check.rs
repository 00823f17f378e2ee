//! Range checks of task sections: the first wrong value names its key.

use runtime::ConfigIssue;

/// `v` must be finite and > 0.
pub fn positive(key: &str, v: f64) -> Result<(), ConfigIssue> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ConfigIssue::new(
            key,
            format!("must be a finite number > 0, got {}", settings::num(v)),
        ))
    }
}

/// `v` must lie in `[lo, hi]`.
pub fn within(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigIssue> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(ConfigIssue::new(
            key,
            format!("must be between {lo} and {hi}, got {}", settings::num(v)),
        ))
    }
}
