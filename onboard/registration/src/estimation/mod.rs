//! Transformation estimation from correspondences (annex F §IV-D): the least-squares rigid
//! transform of matched points (Kabsch), RANSAC with prerejection, and FGR.

mod consensus;
pub mod fgr;
pub mod ransac;
pub mod upright;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// A transform estimated from correspondences, and which of them agree with it.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Maps source points onto target points.
    pub transform: Isometry3<f64>,
    /// Indices (into the correspondence list) within the inlier threshold.
    pub inliers: Vec<usize>,
}

/// The rigid transform minimising Σ w |R s + t − d|² (Kabsch 1976, with weights), or `None`
/// for fewer than 3 pairs or a degenerate (collinear) set.
pub fn kabsch(
    src: &[Vector3<f64>],
    dst: &[Vector3<f64>],
    weights: Option<&[f64]>,
) -> Option<Isometry3<f64>> {
    if src.len() < 3 || src.len() != dst.len() {
        return None;
    }
    let w = |i: usize| weights.map_or(1.0, |w| w[i]);
    let total: f64 = (0..src.len()).map(w).sum();
    if total <= 0.0 {
        return None;
    }
    let cs = (0..src.len()).fold(Vector3::zeros(), |a, i| a + w(i) * src[i]) / total;
    let cd = (0..src.len()).fold(Vector3::zeros(), |a, i| a + w(i) * dst[i]) / total;
    let mut h = Matrix3::zeros();
    for i in 0..src.len() {
        h += w(i) * (src[i] - cs) * (dst[i] - cd).transpose();
    }
    let svd = h.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut s = svd.singular_values;
    s.as_mut_slice().sort_by(|a, b| b.total_cmp(a));
    // Collinear points leave the rotation about their line free.
    if s[1] <= 1e-12 * s[0].max(1e-300) {
        return None;
    }
    let v = v_t.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let r = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    let t = cd - rotation * cs;
    Some(Isometry3::from_parts(Translation3::from(t), rotation))
}

/// Indices of the pairs that `t` brings within `threshold` of each other.
pub fn inliers_of(
    t: &Isometry3<f64>,
    src: &[Vector3<f64>],
    dst: &[Vector3<f64>],
    threshold: f64,
) -> Vec<usize> {
    let t2 = threshold * threshold;
    (0..src.len())
        .filter(|&i| {
            (t * nalgebra::Point3::from(src[i]) - nalgebra::Point3::from(dst[i])).norm_squared()
                <= t2
        })
        .collect()
}
