//! RANSAC over correspondences with prerejection (as PCL's SampleConsensusPrerejective, which
//! annex F's RANSAC-based realizations use): three correspondences per sample, rejected before
//! any fit unless the two triangles' edges have nearly the same lengths; the hypothesis with the
//! most correspondences within the inlier threshold wins and is refitted on them.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::{Estimate, inliers_of, kabsch};

/// RANSAC parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RansacOptions {
    /// Most samples drawn.
    pub max_iterations: usize,
    /// A correspondence within this distance after the transform is an inlier, m.
    pub inlier_m: f64,
    /// Edge-length similarity of the prerejection (PCL's default 0.9): every edge ratio of the
    /// two triangles within [s, 1/s].
    pub edge_similarity: f64,
    /// Stop once this sure that a sample free of outliers was drawn (ours: 0.999).
    pub confidence: f64,
}

impl Default for RansacOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100_000,
            inlier_m: 0.5,
            edge_similarity: 0.9,
            confidence: 0.999,
        }
    }
}

/// Samples per chunk of work; chunk c draws from stream c of the seed, so that the result does
/// not depend on the number of threads.
const CHUNK: usize = 1024;
/// Chunks per round; between rounds the confidence test may stop the search.
const ROUND: usize = 8;

fn edges_agree(s: [&Vector3<f64>; 3], d: [&Vector3<f64>; 3], sim: f64) -> bool {
    for (a, b) in [(0, 1), (1, 2), (2, 0)] {
        let ls = (s[a] - s[b]).norm();
        let ld = (d[a] - d[b]).norm();
        if ls <= 0.0 || ld <= 0.0 {
            return false;
        }
        let r = ls / ld;
        if r < sim || r > 1.0 / sim {
            return false;
        }
    }
    true
}

fn count_inliers(
    t: &nalgebra::Isometry3<f64>,
    src: &[Vector3<f64>],
    dst: &[Vector3<f64>],
    t2: f64,
) -> usize {
    src.iter()
        .zip(dst)
        .filter(|(s, d)| {
            (t * nalgebra::Point3::from(**s) - nalgebra::Point3::from(**d)).norm_squared() <= t2
        })
        .count()
}

/// Estimates the transform from the correspondences `src[i] ↔ dst[i]`, or `None` if no sample
/// passed the prerejection.
pub fn ransac(
    src: &[Vector3<f64>],
    dst: &[Vector3<f64>],
    opt: &RansacOptions,
    seed: u64,
) -> Option<Estimate> {
    let n = src.len();
    if n < 3 || n != dst.len() {
        return None;
    }
    let t2 = opt.inlier_m * opt.inlier_m;
    let mut best: Option<(usize, nalgebra::Isometry3<f64>)> = None;
    let mut drawn = 0usize;
    let mut chunk_index = 0u64;
    while drawn < opt.max_iterations {
        let chunks: Vec<u64> = (chunk_index..chunk_index + ROUND as u64).collect();
        chunk_index += ROUND as u64;
        let round_best = chunks
            .par_iter()
            .map(|&c| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                rng.set_stream(c);
                let mut local: Option<(usize, nalgebra::Isometry3<f64>)> = None;
                for _ in 0..CHUNK {
                    let i = [0; 3].map(|_| rng.random_range(0..n));
                    if i[0] == i[1] || i[1] == i[2] || i[0] == i[2] {
                        continue;
                    }
                    let s = i.map(|k| &src[k]);
                    let d = i.map(|k| &dst[k]);
                    if !edges_agree(s, d, opt.edge_similarity) {
                        continue;
                    }
                    let (s3, d3) = (i.map(|k| src[k]), i.map(|k| dst[k]));
                    let Some(t) = kabsch(&s3, &d3, None) else {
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
            let w = *count as f64 / n as f64;
            let p_good = w * w * w;
            if p_good >= 1.0 {
                break;
            }
            let needed = (1.0 - opt.confidence).ln() / (1.0 - p_good).ln();
            if p_good > 0.0 && (drawn as f64) >= needed {
                break;
            }
        }
    }
    let (_, mut transform) = best?;
    // Refit on the inliers; twice, as the refit can take in a few more.
    let mut inliers = inliers_of(&transform, src, dst, opt.inlier_m);
    for _ in 0..2 {
        let s: Vec<_> = inliers.iter().map(|&i| src[i]).collect();
        let d: Vec<_> = inliers.iter().map(|&i| dst[i]).collect();
        let Some(t) = kabsch(&s, &d, None) else { break };
        let again = inliers_of(&t, src, dst, opt.inlier_m);
        if again.len() < inliers.len() {
            break;
        }
        transform = t;
        inliers = again;
    }
    Some(Estimate { transform, inliers })
}
