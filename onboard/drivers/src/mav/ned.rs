//! NED ↔ ENU, the only place MAVLink's frames meet ours.
//!
//! MAVLink's local frame is NED (x north, y east, z down) with an FRD body (x forward, y right,
//! z down); ours is world ENU (x east, y north, z up) with a FLU body (REP-103). Vectors swap x
//! and y and negate z; yaw is measured from north clockwise in NED and from east
//! counter-clockwise in ENU, so `yaw_enu = π/2 − yaw_ned`; roll keeps its sign and pitch flips
//! (the FRD body's y and z point the other way from FLU's).

use core::f64::consts::{FRAC_PI_2, PI};

/// A NED vector as ENU (the map is its own inverse).
pub fn ned_to_enu(v: [f64; 3]) -> [f64; 3] {
    [v[1], v[0], -v[2]]
}

/// An ENU vector as NED.
pub fn enu_to_ned(v: [f64; 3]) -> [f64; 3] {
    [v[1], v[0], -v[2]]
}

/// Wraps an angle to (−π, π].
pub fn wrap_pi(a: f64) -> f64 {
    let mut a = (a + PI).rem_euclid(2.0 * PI) - PI;
    if a <= -PI {
        a += 2.0 * PI;
    }
    a
}

/// A NED yaw (from north, clockwise) as an ENU yaw (from east, counter-clockwise), wrapped.
pub fn yaw_ned_to_enu(yaw: f64) -> f64 {
    wrap_pi(FRAC_PI_2 - yaw)
}

/// An ENU yaw as a NED yaw, wrapped.
pub fn yaw_enu_to_ned(yaw: f64) -> f64 {
    wrap_pi(FRAC_PI_2 - yaw)
}

/// MAVLink's ATTITUDE (roll, pitch, yaw of FRD in NED) as the quaternion (w, x, y, z) from the
/// FLU body to world ENU.
pub fn attitude_ned_to_enu_quat(roll: f64, pitch: f64, yaw: f64) -> [f64; 4] {
    euler_to_quat(roll, -pitch, yaw_ned_to_enu(yaw))
}

/// The inverse of [`attitude_ned_to_enu_quat`]: (roll, pitch, yaw) of FRD in NED.
pub fn enu_quat_to_attitude_ned(q: [f64; 4]) -> [f64; 3] {
    let [r, p, y] = quat_to_euler(q);
    [r, -p, yaw_enu_to_ned(y)]
}

/// The quaternion of intrinsic Z-Y-X (yaw, pitch, roll) angles.
pub fn euler_to_quat(roll: f64, pitch: f64, yaw: f64) -> [f64; 4] {
    let (sr, cr) = (roll * 0.5).sin_cos();
    let (sp, cp) = (pitch * 0.5).sin_cos();
    let (sy, cy) = (yaw * 0.5).sin_cos();
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// Z-Y-X (roll, pitch, yaw) of a unit quaternion (w, x, y, z).
pub fn quat_to_euler(q: [f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [roll, pitch, yaw]
}

/// Rotates `v` by the unit quaternion `q` (w, x, y, z).
pub fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    // v' = v + 2w (u × v) + 2 u × (u × v), u = (x, y, z).
    let u = [x, y, z];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let t = cross(u, v).map(|c| 2.0 * c);
    let ut = cross(u, t);
    [
        v[0] + w * t[0] + ut[0],
        v[1] + w * t[1] + ut[1],
        v[2] + w * t[2] + ut[2],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn vectors_swap_and_round_trip() {
        // 1 m north, 2 m east, 3 m down is 2 m east, 1 m north, 3 m below.
        assert_eq!(ned_to_enu([1.0, 2.0, 3.0]), [2.0, 1.0, -3.0]);
        assert_eq!(enu_to_ned([2.0, 1.0, -3.0]), [1.0, 2.0, 3.0]);
        for v in [[0.3, -7.0, 2.5], [-1e3, 4.0, -0.01]] {
            assert_eq!(ned_to_enu(enu_to_ned(v)), v);
        }
    }

    #[test]
    fn yaw_maps_north_and_east_and_round_trips() {
        // Facing north: NED yaw 0, ENU yaw π/2. Facing east: NED π/2, ENU 0.
        assert!(close(yaw_ned_to_enu(0.0), FRAC_PI_2));
        assert!(close(yaw_ned_to_enu(FRAC_PI_2), 0.0));
        // Facing west: NED −π/2 (or 3π/2), ENU π.
        assert!(close(yaw_ned_to_enu(-FRAC_PI_2).abs(), PI));
        for k in -20..=20 {
            let y = k as f64 * 0.37;
            assert!(close(yaw_ned_to_enu(yaw_enu_to_ned(y)), wrap_pi(y)), "{y}");
        }
    }

    #[test]
    fn attitude_quaternion_points_the_nose_the_right_way() {
        // Yaw 0 in NED: the nose (FLU x) points north, ENU (0, 1, 0).
        let q = attitude_ned_to_enu_quat(0.0, 0.0, 0.0);
        let nose = rotate(q, [1.0, 0.0, 0.0]);
        assert!(close(nose[0], 0.0) && close(nose[1], 1.0) && close(nose[2], 0.0));
        // Nose up 0.3 rad (NED pitch positive is nose up): the nose climbs in ENU.
        let q = attitude_ned_to_enu_quat(0.0, 0.3, FRAC_PI_2);
        let nose = rotate(q, [1.0, 0.0, 0.0]);
        assert!(
            close(nose[0], 0.3_f64.cos()) && close(nose[2], 0.3_f64.sin()),
            "{nose:?}"
        );
        // Right wing down (NED roll positive): FLU's left wing (y) goes up.
        let q = attitude_ned_to_enu_quat(0.2, 0.0, 0.0);
        let left = rotate(q, [0.0, 1.0, 0.0]);
        assert!(left[2] > 0.19, "{left:?}");
        // Round trips.
        for (r, p, y) in [(0.1, -0.2, 2.5), (-0.4, 0.3, -3.0), (0.0, 0.0, 0.7)] {
            let [r2, p2, y2] = enu_quat_to_attitude_ned(attitude_ned_to_enu_quat(r, p, y));
            assert!(
                close(r, r2) && close(p, p2) && close(wrap_pi(y), y2),
                "{r} {p} {y}"
            );
        }
    }
}
