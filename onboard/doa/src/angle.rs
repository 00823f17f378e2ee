//! Angle helpers: wrapping to (-pi, pi] and the angle between two directions.

use core::f64::consts::{PI, TAU};

/// Wraps an angle to (-pi, pi]; a non-finite angle stays non-finite.
pub fn wrap_pi(a: f64) -> f64 {
    if !a.is_finite() {
        return a;
    }
    let mut w = libm::fmod(a + PI, TAU);
    if w <= 0.0 {
        w += TAU;
    }
    w - PI
}

/// The absolute angle between two directions, in [0, pi].
pub fn angle_between(a: f64, b: f64) -> f64 {
    libm::fabs(wrap_pi(a - b))
}

/// Rotates a 2-vector by `yaw` (counter-clockwise, REP-103).
pub fn rotate(v: [f64; 2], yaw: f64) -> [f64; 2] {
    let (s, c) = libm::sincos(yaw);
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_into_half_open_interval() {
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(0.5) - 0.5).abs() < 1e-12);
        assert!((wrap_pi(-0.5 - TAU) + 0.5).abs() < 1e-12);
        assert!(wrap_pi(f64::NAN).is_nan());
        assert!((angle_between(3.1, -3.1) - (TAU - 6.2)).abs() < 1e-12);
    }

    #[test]
    fn rotation_is_counter_clockwise() {
        let v = rotate([1.0, 0.0], PI / 2.0);
        assert!(v[0].abs() < 1e-12 && (v[1] - 1.0).abs() < 1e-12);
    }
}
