//! Angle helpers of the estimator: the angle between two directions, a rotation (wrapping is
//! `hal::angle::wrap`).

use hal::angle::wrap;

/// The absolute angle between two directions, in [0, pi].
pub fn angle_between(a: f64, b: f64) -> f64 {
    libm::fabs(wrap(a - b))
}

/// Rotates a 2-vector by `yaw` (counter-clockwise, REP-103).
pub fn rotate(v: [f64; 2], yaw: f64) -> [f64; 2] {
    let (s, c) = libm::sincos(yaw);
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    #[test]
    fn rotation_is_counter_clockwise() {
        let v = rotate([1.0, 0.0], PI / 2.0);
        assert!(v[0].abs() < 1e-12 && (v[1] - 1.0).abs() < 1e-12);
    }
}
