//! RANSAC for gravity-aligned clouds (ours): both robots carry an IMU, so the transform between
//! their maps is a rotation about z and a translation, four degrees of freedom. Two
//! correspondences fix such a hypothesis instead of three, so a sample is free of outliers with
//! probability w² instead of w³: with the one-in-a-hundred inlier fractions of descriptors
//! matched across sensors, that is the difference between a few and a few hundred good samples
//! in 100 000. The prerejection is PCL's edge test on the horizontal span, and the two heights
//! must differ alike.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::Estimate;
use super::consensus::{Sampling, consensus};

/// Upright RANSAC parameters (ours).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UprightOptions {
    /// Most samples drawn.
    pub max_iterations: usize,
    /// A correspondence within this distance after the transform is an inlier, m.
    pub inlier_m: f64,
    /// Ratio of the two horizontal spans within [s, 1/s] (PCL's edge similarity, 0.9).
    pub edge_similarity: f64,
    /// Shortest horizontal span of a sample, m: a shorter one fixes the yaw poorly.
    pub min_span_m: f64,
    /// Largest difference of the two height differences, m.
    pub height_tolerance_m: f64,
    /// Stop once this sure that a sample free of outliers was drawn.
    pub confidence: f64,
}

impl Default for UprightOptions {
    fn default() -> Self {
        Self {
            max_iterations: 200_000,
            inlier_m: 1.0,
            edge_similarity: 0.9,
            min_span_m: 2.0,
            height_tolerance_m: 0.5,
            confidence: 0.999,
        }
    }
}

/// The least-squares rotation about z and translation mapping `src` onto `dst` (closed form:
/// the yaw from the centred horizontal cross and dot sums), or `None` for fewer than 2 pairs or
/// no horizontal spread.
pub fn upright_fit(src: &[Vector3<f64>], dst: &[Vector3<f64>]) -> Option<Isometry3<f64>> {
    if src.len() < 2 || src.len() != dst.len() {
        return None;
    }
    let n = src.len() as f64;
    let cs = src.iter().sum::<Vector3<f64>>() / n;
    let cd = dst.iter().sum::<Vector3<f64>>() / n;
    let (mut cross, mut dot) = (0.0, 0.0);
    for (s, d) in src.iter().zip(dst) {
        let (s, d) = (s - cs, d - cd);
        cross += s.x * d.y - s.y * d.x;
        dot += s.x * d.x + s.y * d.y;
    }
    if cross.hypot(dot) <= 1e-12 {
        return None;
    }
    let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), cross.atan2(dot));
    let t = cd - rotation * cs;
    Some(Isometry3::from_parts(Translation3::from(t), rotation))
}

/// Whether the pairs (a, b) of `src` and of `dst` can be the same two places under an upright
/// transform.
fn spans_agree(s: [&Vector3<f64>; 2], d: [&Vector3<f64>; 2], opt: &UprightOptions) -> bool {
    let (ds, dd) = (s[1] - s[0], d[1] - d[0]);
    let (hs, hd) = (ds.xy().norm(), dd.xy().norm());
    if hs < opt.min_span_m || hd < opt.min_span_m {
        return false;
    }
    let r = hs / hd;
    r >= opt.edge_similarity
        && r <= 1.0 / opt.edge_similarity
        && (ds.z - dd.z).abs() <= opt.height_tolerance_m
}

/// Estimates the upright transform from the correspondences `src[i] ↔ dst[i]`, or `None` if no
/// sample passed the prerejection.
pub fn ransac_upright(
    src: &[Vector3<f64>],
    dst: &[Vector3<f64>],
    opt: &UprightOptions,
    seed: u64,
) -> Option<Estimate> {
    let n = src.len();
    if n < 2 || n != dst.len() {
        return None;
    }
    let sampling = Sampling {
        max_iterations: opt.max_iterations,
        confidence: opt.confidence,
        sample_size: 2,
        inlier_m: opt.inlier_m,
    };
    let hypothesis = |rng: &mut ChaCha8Rng| {
        let (a, b) = (rng.random_range(0..n), rng.random_range(0..n));
        if a == b || !spans_agree([&src[a], &src[b]], [&dst[a], &dst[b]], opt) {
            return None;
        }
        upright_fit(&[src[a], src[b]], &[dst[a], dst[b]])
    };
    consensus(src, dst, &sampling, seed, hypothesis, upright_fit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    fn truth() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(12.0, -4.0, 1.5),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 2.2),
        )
    }

    /// Points on a 40 m square, 3 m of height, from a small LCG.
    fn scatter(n: usize, mut state: u64) -> Vec<Vector3<f64>> {
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        (0..n)
            .map(|_| Vector3::new(40.0 * next(), 40.0 * next(), 3.0 * next()))
            .collect()
    }

    #[test]
    fn the_fit_recovers_an_upright_transform_exactly() {
        let src = scatter(20, 1);
        let dst: Vec<_> = src
            .iter()
            .map(|p| truth() * Point3::from(*p))
            .map(|p| p.coords)
            .collect();
        let t = upright_fit(&src, &dst).expect("a fit");
        assert!((t.translation.vector - truth().translation.vector).norm() < 1e-9);
        assert!(t.rotation.angle_to(&truth().rotation) < 1e-9);
        assert!(upright_fit(&src[..1], &dst[..1]).is_none());
    }

    #[test]
    fn ninety_eight_percent_outliers_do_not_hide_the_transform() {
        // 40 true pairs among 2000: w = 0.02, so w³ RANSAC would need ~860 000 samples.
        let src = scatter(2000, 2);
        let noise = scatter(2000, 3);
        let dst: Vec<_> = src
            .iter()
            .zip(&noise)
            .enumerate()
            .map(|(i, (p, q))| {
                if i % 50 == 0 {
                    (truth() * Point3::from(*p)).coords + (q - Vector3::new(20.0, 20.0, 1.5)) * 0.01
                } else {
                    *q
                }
            })
            .collect();
        let e = ransac_upright(&src, &dst, &UprightOptions::default(), 7).expect("an estimate");
        assert!((e.transform.translation.vector - truth().translation.vector).norm() < 0.2);
        assert!(e.transform.rotation.angle_to(&truth().rotation) < 0.01);
        assert!(e.inliers.len() >= 40, "{} inliers", e.inliers.len());
        assert!(ransac_upright(&src[..1], &dst[..1], &UprightOptions::default(), 7).is_none());
    }
}
