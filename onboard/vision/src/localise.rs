//! The object's CoG relative to the MAV from one detection, reference §IV-A eqs. 1-3.
//!
//! The object is taken as flat with its CoG in its top plane (§IV-A). Heights: `height_m` is the
//! MAV *base frame's* height above the object's top plane (what the servoing holds, §IV-B). Eq. 2's
//! h is the height of the *camera centre* above that plane, so it is derived here as
//! h_c = height_m + (ᵂR_m ᴹt_m,c)_z (the mount offset rotated into the world); with it eq. 3's
//! result has z = −height_m exactly and the x, y that the gripper must travel.

use hal::camera::CameraMount;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// Below this |z| of the world ray the object is at or above the horizon (rays flatter than
/// about 0.06° below it would put the object kilometres away).
const HORIZON_EPS: f64 = 1e-3;

/// World-ENU offset from the MAV base to the object's CoG (eq. 3's ᵂt_m,o).
///
/// `normalized` is the detection's CoG on the undistorted camera's normalized image plane
/// (x/z, y/z), `height_m` the base's height above the object's top plane, `attitude_wxyz` the
/// base's attitude ᵂR_m (body FLU to world ENU, any norm), `mount` the camera's ᴹR_c and ᴹt_m,c.
/// `None` when the ray points at or above the horizon or the camera is not above the plane.
pub fn relative_position(
    normalized: [f64; 2],
    height_m: f64,
    attitude_wxyz: [f64; 4],
    mount: &CameraMount,
) -> Option<[f64; 3]> {
    let [w, x, y, z] = attitude_wxyz;
    let q = Quaternion::new(w, x, y, z);
    if q.norm().partial_cmp(&0.0) != Some(core::cmp::Ordering::Greater)
        || !height_m.is_finite()
        || !normalized.iter().all(|v| v.is_finite())
    {
        return None;
    }
    let w_r_m = UnitQuaternion::from_quaternion(q)
        .to_rotation_matrix()
        .into_inner();
    let m = &mount.rotation_body_from_camera;
    let m_r_c = Matrix3::new(
        m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
    );
    let m_t_mc = Vector3::from(mount.offset_body_m);
    // Eq. 1: ᵂR_c,oi = ᵂR_m ᴹR_c ᶜR_c,oi, applied to the ray ᶜt_c,oi = (x, y, 1) through the CoG
    // on the normalized image plane, gives ᵂt_c,oi.
    let c_t_coi = Vector3::new(normalized[0], normalized[1], 1.0);
    let w_r_c = w_r_m * m_r_c;
    let w_t_coi = w_r_c * c_t_coi;
    let down = w_t_coi.z;
    if down > -HORIZON_EPS * w_t_coi.norm() {
        return None;
    }
    let camera_height = height_m + (w_r_m * m_t_mc).z;
    if camera_height <= 0.0 {
        return None;
    }
    // Eq. 2: scale the ray so that it descends exactly the camera's height.
    let c_t_oi = c_t_coi * (-camera_height / down);
    // Eq. 3.
    let w_t_mo = w_r_m * (m_t_mc + m_r_c * c_t_oi);
    Some([w_t_mo.x, w_t_mo.y, w_t_mo.z])
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Builds a case forwards: object at a world offset, camera where the mount puts it, and the
    /// normalized coordinates the camera would see; the inverse must recover the offset.
    #[test]
    fn round_trips_tilted_attitudes_and_random_offsets() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mount = CameraMount::default();
        let m = &mount.rotation_body_from_camera;
        let m_r_c = Matrix3::new(
            m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
        );
        let mut checked = 0;
        for _ in 0..2000 {
            let tilt = 20f64.to_radians();
            let att = UnitQuaternion::from_euler_angles(
                rng.random_range(-tilt..tilt),
                rng.random_range(-tilt..tilt),
                rng.random_range(-3.2..3.2),
            );
            let height = rng.random_range(0.3..3.0);
            let offset = Vector3::new(
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
                -height,
            );
            // Camera centre relative to the base, world frame; object relative to the camera.
            let cam = att * Vector3::from(mount.offset_body_m);
            let c = m_r_c.transpose() * (att.inverse() * (offset - cam));
            if c.z <= 0.05 {
                continue; // behind or beside the camera: not a case the detector can give
            }
            let normalized = [c.x / c.z, c.y / c.z];
            let q = att.into_inner();
            let got = relative_position(normalized, height, [q.w, q.i, q.j, q.k], &mount)
                .expect("below the horizon");
            for (g, e) in got.iter().zip(offset.iter()) {
                assert!((g - e).abs() < 1e-9, "got {got:?}, expected {offset:?}");
            }
            checked += 1;
        }
        assert!(checked > 1500, "only {checked} cases in view");
    }

    #[test]
    fn level_hover_straight_down_is_the_mount_offset() {
        let mount = CameraMount::default();
        let got = relative_position([0.0, 0.0], 1.0, [1.0, 0.0, 0.0, 0.0], &mount).expect("down");
        assert!(
            (got[0] - 0.06).abs() < 1e-12 && got[1].abs() < 1e-12 && (got[2] + 1.0).abs() < 1e-12
        );
        // Image right (+x_c) is the MAV's right (−y_b): at yaw 0 that is world −y.
        let right = relative_position([0.5, 0.0], 1.0, [1.0, 0.0, 0.0, 0.0], &mount).expect("down");
        assert!((right[1] + 0.5 * 0.96).abs() < 1e-12, "{right:?}");
    }

    #[test]
    fn at_or_above_the_horizon_is_none() {
        let mount = CameraMount::default();
        // Pitched 90° nose down, the optical axis looks backwards along the horizon.
        let s = std::f64::consts::FRAC_1_SQRT_2;
        assert_eq!(
            relative_position([0.0, 0.0], 1.0, [s, 0.0, s, 0.0], &mount),
            None
        );
        assert_eq!(
            relative_position([0.0, 0.0], 1.0, [0.0, 1.0, 0.0, 0.0], &mount),
            None,
            "upside down"
        );
        assert_eq!(
            relative_position([0.0, 0.0], -0.5, [1.0, 0.0, 0.0, 0.0], &mount),
            None,
            "below the plane"
        );
        assert_eq!(
            relative_position([0.0, 0.0], 1.0, [0.0; 4], &mount),
            None,
            "no attitude"
        );
    }
}
