//! What an estimator hands back: a robot-frame gradient and its angular uncertainty.

/// One estimator's result before it becomes a [`crate::DoaOutput`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// RSS gradient in the robot frame, dB/m.
    pub gradient_robot: [f64; 2],
    /// Standard deviation of the gradient's direction, rad (from the estimator's own error model).
    pub angle_std_rad: f64,
    /// Adapters that contributed.
    pub adapters_used: u8,
}

/// The angular standard deviation of direction `g` given the 2x2 covariance `c` of `g`.
///
/// Linearised: the spread of `g` across its own direction divided by its length; infinite for a
/// zero gradient.
pub fn angle_std(g: [f64; 2], c: [[f64; 2]; 2]) -> f64 {
    let norm = libm::hypot(g[0], g[1]);
    if norm.is_nan() || norm <= 0.0 {
        return f64::INFINITY;
    }
    let p = [-g[1] / norm, g[0] / norm];
    let var = p[0] * (c[0][0] * p[0] + c[0][1] * p[1]) + p[1] * (c[1][0] * p[0] + c[1][1] * p[1]);
    libm::sqrt(var.max(0.0)) / norm
}

/// Confidence in [0, 1] from an angular standard deviation: 1 / (1 + (std / ref)^2).
///
/// Our choice of form: 1 for a certain direction, 1/2 at the reference spread, falling as the
/// inverse square beyond it; NaN gives 0.
pub fn confidence(angle_std_rad: f64, reference_rad: f64) -> f64 {
    let r = angle_std_rad / reference_rad;
    let c = 1.0 / (1.0 + r * r);
    if c.is_finite() {
        c.clamp(0.0, 1.0)
    } else {
        0.0
    }
}
