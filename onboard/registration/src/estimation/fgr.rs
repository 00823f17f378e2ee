//! FGR, fast global registration (Zhou, Park and Koltun 2016; annex F ref. [16]): the tuple test
//! prunes correspondences, then a Gauss–Newton descent of the scaled Geman–McClure cost
//! Σ μ r²/(μ + r²) with graduated non-convexity (μ from large, divided by 1.4 every 4 of 64
//! iterations), written as iteratively re-weighted least squares over the 6-dof twist.

use nalgebra::{Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3, Vector6};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{Estimate, inliers_of};

/// FGR parameters (Zhou 2016's published defaults where it has them).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FgrOptions {
    /// Gauss–Newton iterations (64).
    pub iterations: usize,
    /// μ is divided by this every 4 iterations (1.4).
    pub div_factor: f64,
    /// Tuple test: the edge ratios of two correspondence triangles within [s, 1/s] (0.95).
    pub tuple_scale: f64,
    /// Tuples kept at most (1000).
    pub tuple_max: usize,
    /// μ stops decreasing at this distance squared, and a correspondence within it after the
    /// optimisation is an inlier, m.
    pub inlier_m: f64,
}

impl Default for FgrOptions {
    fn default() -> Self {
        Self {
            iterations: 64,
            div_factor: 1.4,
            tuple_scale: 0.95,
            tuple_max: 1000,
            inlier_m: 0.5,
        }
    }
}

/// Indices of the correspondences in tuples whose three edges keep their lengths.
pub fn tuple_test(
    src: &[Vector3<f64>],
    dst: &[Vector3<f64>],
    opt: &FgrOptions,
    rng: &mut ChaCha8Rng,
) -> Vec<usize> {
    let n = src.len();
    let mut kept = Vec::new();
    let mut tuples = 0;
    // Zhou 2016's code tries 100 times the number of correspondences.
    for _ in 0..n.saturating_mul(100) {
        let i = [0; 3].map(|_| rng.random_range(0..n));
        if i[0] == i[1] || i[1] == i[2] || i[0] == i[2] {
            continue;
        }
        let ok = [(0, 1), (1, 2), (2, 0)].iter().all(|&(a, b)| {
            let ls = (src[i[a]] - src[i[b]]).norm();
            let ld = (dst[i[a]] - dst[i[b]]).norm();
            ls > 0.0 && ld > 0.0 && {
                let r = ls / ld;
                r > opt.tuple_scale && r < 1.0 / opt.tuple_scale
            }
        });
        if ok {
            kept.extend_from_slice(&i);
            tuples += 1;
            if tuples >= opt.tuple_max {
                break;
            }
        }
    }
    kept.sort_unstable();
    kept.dedup();
    kept
}

/// Estimates the transform from the correspondences `src[i] ↔ dst[i]`; `None` if fewer than 3
/// survive the tuple test or the normal equations are singular from the start.
pub fn fgr(
    src: &[Vector3<f64>],
    dst: &[Vector3<f64>],
    opt: &FgrOptions,
    seed: u64,
) -> Option<Estimate> {
    if src.len() < 3 || src.len() != dst.len() {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let kept = tuple_test(src, dst, opt, &mut rng);
    if kept.len() < 3 {
        return None;
    }
    // Zhou 2016 normalises both sets to a unit scale so that μ's schedule is scale-free.
    let mean = |v: &[Vector3<f64>]| {
        kept.iter().fold(Vector3::zeros(), |a, &i| a + v[i]) / kept.len() as f64
    };
    let (ms, md) = (mean(src), mean(dst));
    let scale = kept
        .iter()
        .map(|&i| (src[i] - ms).norm().max((dst[i] - md).norm()))
        .fold(0.0f64, f64::max)
        .max(1e-9);
    let p: Vec<Vector3<f64>> = kept.iter().map(|&i| (src[i] - ms) / scale).collect();
    let q: Vec<Vector3<f64>> = kept.iter().map(|&i| (dst[i] - md) / scale).collect();
    let mu_min = (opt.inlier_m / scale).powi(2);
    let mut mu = 1.0f64;
    let mut t = Isometry3::<f64>::identity();
    for it in 0..opt.iterations {
        if it > 0 && it % 4 == 0 && mu > mu_min {
            mu = (mu / opt.div_factor).max(mu_min);
        }
        let mut jtj = Matrix6::<f64>::zeros();
        let mut jtr = Vector6::<f64>::zeros();
        for (pi, qi) in p.iter().zip(&q) {
            let tp = t * Point3::from(*pi);
            let r = tp.coords - qi;
            // The line process's closed form: l = (μ / (μ + r²))².
            let l = (mu / (mu + r.norm_squared())).powi(2);
            // r(ξ) ≈ r + ω × Tp + τ for the twist ξ = (ω, τ) applied on the left.
            for axis in 0..3 {
                let mut jr = Vector6::zeros();
                let e = Vector3::ith(axis, 1.0);
                // (ω × Tp)_a = ω · (Tp × e_a).
                let row = tp.coords.cross(&e);
                jr[0] = row[0];
                jr[1] = row[1];
                jr[2] = row[2];
                jr[3 + axis] = 1.0;
                jtj += l * jr * jr.transpose();
                jtr += l * jr * r[axis];
            }
        }
        let Some(delta) = jtj.cholesky().map(|c| c.solve(&(-jtr))) else {
            if it == 0 {
                return None;
            }
            break;
        };
        let rotation = UnitQuaternion::from_scaled_axis(Vector3::new(delta[0], delta[1], delta[2]));
        let step = Isometry3::from_parts(Translation3::new(delta[3], delta[4], delta[5]), rotation);
        t = step * t;
    }
    // Back to metres: x ↦ scale·T((x − ms)/scale) + md.
    let rotation = t.rotation;
    let translation = md + scale * t.translation.vector - rotation * ms;
    let transform = Isometry3::from_parts(Translation3::from(translation), rotation);
    let inliers = inliers_of(&transform, src, dst, opt.inlier_m);
    Some(Estimate { transform, inliers })
}
