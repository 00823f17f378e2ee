//! The rotational part of a cluster's fit (annex E §III-B, after eq. 8): the polar decomposition
//! A_r = R S, with R the nearest proper rotation to A_r.
//!
//! By SVD, A_r = U Σ Vᵀ, R = U Vᵀ; when det(U Vᵀ) < 0 (a reflection-like A_r, e.g. a cluster
//! pushed through itself) the column of U for the smallest singular value is negated, which gives
//! the rotation nearest A_r among det = +1 (Kabsch's correction).

use nalgebra::Matrix3;

/// The rotation R of A_r = R S (det R = +1); `None` if A_r is not finite or the SVD does not
/// converge.
pub fn polar_rotation(a_r: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    if !a_r.iter().all(|v| v.is_finite()) {
        return None;
    }
    // nalgebra's 3×3 SVD sorts singular values in descending order: column 2 is the smallest.
    let svd = a_r.try_svd(true, true, f64::EPSILON, 1000)?;
    let (mut u, v_t) = (svd.u?, svd.v_t?);
    if (u * v_t).determinant() < 0.0 {
        u.column_mut(2).neg_mut();
    }
    Some(u * v_t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Vector3};

    fn is_rotation(r: &Matrix3<f64>) -> bool {
        (r.transpose() * r - Matrix3::identity()).norm() < 1e-12
            && (r.determinant() - 1.0).abs() < 1e-12
    }

    #[test]
    fn rotation_times_stretch() {
        let q = Rotation3::from_axis_angle(&Vector3::y_axis(), 0.7).into_inner();
        let s = Matrix3::new(2.0, 0.3, 0.0, 0.3, 1.0, 0.1, 0.0, 0.1, 0.5);
        let r = polar_rotation(&(q * s)).expect("svd");
        assert!(is_rotation(&r));
        assert!((r - q).norm() < 1e-12);
    }

    #[test]
    fn reflection_gives_proper_rotation() {
        // A mirror in z (det = −1): the nearest rotation flips the smallest direction instead.
        let a = Matrix3::from_diagonal(&Vector3::new(3.0, 2.0, -0.5));
        let r = polar_rotation(&a).expect("svd");
        assert!(is_rotation(&r));
        assert!((r - Matrix3::identity()).norm() < 1e-12);
        // A rotated mirror, and a rank-2 (flat cluster) input.
        let q = Rotation3::from_euler_angles(0.3, -0.2, 1.1).into_inner();
        let r = polar_rotation(&(q * a)).expect("svd");
        assert!(is_rotation(&r));
        assert!((r - q).norm() < 1e-12);
        let flat = q * Matrix3::from_diagonal(&Vector3::new(2.0, 1.0, 0.0));
        let r = polar_rotation(&flat).expect("svd");
        assert!(is_rotation(&r));
        assert!((r - q).norm() < 1e-9);
    }

    #[test]
    fn non_finite_is_none() {
        let mut a = Matrix3::identity();
        a[(1, 2)] = f64::NAN;
        assert!(polar_rotation(&a).is_none());
    }
}
