//! The sampling loop and the refit that the RANSACs share (table I's three-point one and the
//! upright two-point one): samples drawn in chunks on all cores, each chunk from its own stream
//! of the seed so that the result does not depend on the number of threads; the hypothesis with
//! the most correspondences within the threshold wins, and is refitted on them.

use nalgebra::{Isometry3, Point3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::{Estimate, inliers_of};

/// Samples per chunk of work.
const CHUNK: usize = 1024;
/// Chunks per round; between rounds the confidence test may stop the search.
const ROUND: usize = 8;

/// How long to sample.
pub(crate) struct Sampling {
    /// Most samples drawn.
    pub max_iterations: usize,
    /// Stop once this sure that a sample free of outliers was drawn.
    pub confidence: f64,
    /// Correspondences per sample: a sample is clean with probability w^size.
    pub sample_size: i32,
    /// A correspondence within this distance after the transform is an inlier, m.
    pub inlier_m: f64,
}

fn count_inliers(t: &Isometry3<f64>, src: &[Vector3<f64>], dst: &[Vector3<f64>], t2: f64) -> usize {
    src.iter()
        .zip(dst)
        .filter(|(s, d)| (t * Point3::from(**s) - Point3::from(**d)).norm_squared() <= t2)
        .count()
}

/// The hypothesis (from `hypothesis`, which draws one sample from the generator it is given,
/// or `None` where the sample is rejected) with the most inliers among `src[i] ↔ dst[i]`, then
/// refitted by `fit` on its inliers; `None` if no sample gave a hypothesis.
pub(crate) fn consensus(
    src: &[Vector3<f64>],
    dst: &[Vector3<f64>],
    sampling: &Sampling,
    seed: u64,
    hypothesis: impl Fn(&mut ChaCha8Rng) -> Option<Isometry3<f64>> + Sync,
    fit: impl Fn(&[Vector3<f64>], &[Vector3<f64>]) -> Option<Isometry3<f64>>,
) -> Option<Estimate> {
    let n = src.len();
    let t2 = sampling.inlier_m * sampling.inlier_m;
    let mut best: Option<(usize, Isometry3<f64>)> = None;
    let mut drawn = 0usize;
    let mut chunk_index = 0u64;
    while drawn < sampling.max_iterations {
        let chunks: Vec<u64> = (chunk_index..chunk_index + ROUND as u64).collect();
        chunk_index += ROUND as u64;
        let round_best = chunks
            .par_iter()
            .map(|&c| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(c);
                let mut local: Option<(usize, Isometry3<f64>)> = None;
                for _ in 0..CHUNK {
                    let Some(t) = hypothesis(&mut rng) else {
                        continue;
                    };
                    let count = count_inliers(&t, src, dst, t2);
                    if local.as_ref().is_none_or(|(c, _)| count > *c) {
                        local = Some((count, t));
                    }
                }
                local
            })
            .collect::<Vec<_>>();
        // Chunks in order, so ties go to the earliest.
        for (count, t) in round_best.into_iter().flatten() {
            if best.as_ref().is_none_or(|(c, _)| count > *c) {
                best = Some((count, t));
            }
        }
        drawn += ROUND * CHUNK;
        if let Some((count, _)) = &best {
            let w = *count as f64 / n.max(1) as f64;
            let p_good = w.powi(sampling.sample_size);
            if p_good >= 1.0 {
                break;
            }
            let needed = (1.0 - sampling.confidence).ln() / (1.0 - p_good).ln();
            if p_good > 0.0 && (drawn as f64) >= needed {
                break;
            }
        }
    }
    let (_, mut transform) = best?;
    // Refit on the inliers; twice, as the refit can take in a few more.
    let mut inliers = inliers_of(&transform, src, dst, sampling.inlier_m);
    for _ in 0..2 {
        let s: Vec<_> = inliers.iter().map(|&i| src[i]).collect();
        let d: Vec<_> = inliers.iter().map(|&i| dst[i]).collect();
        let Some(t) = fit(&s, &d) else { break };
        let again = inliers_of(&t, src, dst, sampling.inlier_m);
        if again.len() < inliers.len() {
            break;
        }
        transform = t;
        inliers = again;
    }
    Some(Estimate { transform, inliers })
}
