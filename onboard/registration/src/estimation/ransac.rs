//! RANSAC over correspondences with prerejection (as PCL's SampleConsensusPrerejective, which
//! annex F's RANSAC-based realizations use): three correspondences per sample, rejected before
//! any fit unless the two triangles' edges have nearly the same lengths; the hypothesis with the
//! most correspondences within the inlier threshold wins and is refitted on them.

use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::consensus::{Sampling, consensus};
use super::{Estimate, kabsch};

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
    let sampling = Sampling {
        max_iterations: opt.max_iterations,
        confidence: opt.confidence,
        sample_size: 3,
        inlier_m: opt.inlier_m,
    };
    let hypothesis = |rng: &mut ChaCha8Rng| {
        let i = [0; 3].map(|_| rng.random_range(0..n));
        if i[0] == i[1] || i[1] == i[2] || i[0] == i[2] {
            return None;
        }
        if !edges_agree(i.map(|k| &src[k]), i.map(|k| &dst[k]), opt.edge_similarity) {
            return None;
        }
        kabsch(&i.map(|k| src[k]), &i.map(|k| dst[k]), None)
    };
    consensus(src, dst, &sampling, seed, hypothesis, |s, d| {
        kabsch(s, d, None)
    })
}
