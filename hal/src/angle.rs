//! Angle helpers shared by every crate (REP-103: yaw counter-clockwise positive, in (-π, π]).

use core::f64::consts::{PI, TAU};

/// `a` wrapped into (-π, π]; a non-finite angle stays non-finite.
pub fn wrap(a: f64) -> f64 {
    // `%` keeps the sign of `a`, so at most one correction brings it into range, and an angle
    // already in range comes back bit for bit.
    let mut w = a % TAU;
    if w <= -PI {
        w += TAU;
    } else if w > PI {
        w -= TAU;
    }
    w
}

/// The smallest signed difference `a - b` of two angles, in (-π, π].
pub fn diff(a: f64, b: f64) -> f64 {
    wrap(a - b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_into_the_half_open_interval() {
        assert!((wrap(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap(-PI) - PI).abs() < 1e-12);
        assert_eq!(wrap(0.5), 0.5);
        assert!((wrap(-0.5 - TAU) + 0.5).abs() < 1e-12);
        assert!((diff(0.1, TAU - 0.1) - 0.2).abs() < 1e-12);
        assert!(wrap(f64::NAN).is_nan());
        for k in -50..50 {
            let w = wrap(k as f64 * 0.37);
            assert!(w > -PI && w <= PI, "{w}");
        }
    }
}
