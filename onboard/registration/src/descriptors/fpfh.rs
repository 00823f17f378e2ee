//! FPFH, fast point feature histograms (Rusu 2009; annex F ref. [21]): for each point, the
//! simplified histograms (SPFH) of the Darboux-frame angles to its neighbours, plus the
//! distance-weighted SPFH of those neighbours. 3 features × 11 bins = 33.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use super::Descriptors;
use crate::cloud::PointCloud;
use crate::search::Tree3;

/// Bins per angular feature (Rusu 2009, as PCL).
pub const BINS: usize = 11;
/// Descriptor width.
pub const DIM: usize = 3 * BINS;

/// The pair features (θ, α = v·n_t, φ = u·d/|d|) of two oriented points, PCL's
/// `computePairFeatures`: the source of the Darboux frame is the point whose normal is more
/// nearly along the line between them, which makes the triple symmetric in the pair.
pub fn pair_features(
    p1: Vector3<f32>,
    n1: Vector3<f32>,
    p2: Vector3<f32>,
    n2: Vector3<f32>,
) -> Option<[f32; 3]> {
    let mut d = p2 - p1;
    let len = d.norm();
    if len <= f32::EPSILON {
        return None;
    }
    d /= len;
    let (a1, a2) = (n1.dot(&d), n2.dot(&d));
    // acos(|a1|) > acos(|a2|), without the arc cosines.
    let (u, nt, phi) = if a1.abs() < a2.abs() {
        d = -d;
        (n2, n1, -a2)
    } else {
        (n1, n2, a1)
    };
    let v = d.cross(&u).try_normalize(f32::EPSILON)?;
    let w = u.cross(&v);
    let alpha = v.dot(&nt);
    let theta = w.dot(&nt).atan2(u.dot(&nt));
    Some([theta, alpha, phi])
}

fn bin(value: f32, lo: f32, hi: f32) -> usize {
    let b = ((value - lo) / (hi - lo) * BINS as f32).floor();
    (b.max(0.0) as usize).min(BINS - 1)
}

/// Adds one pair's features to a 33-bin histogram with weight `w`.
pub fn add_pair(hist: &mut [f32; DIM], f: [f32; 3], w: f32) {
    use std::f32::consts::PI;
    hist[bin(f[0], -PI, PI)] += w;
    hist[BINS + bin(f[1], -1.0, 1.0)] += w;
    hist[2 * BINS + bin(f[2], -1.0, 1.0)] += w;
}

/// Scales each of the three sub-histograms to sum 100 (PCL's convention).
fn normalise(hist: &mut [f32; DIM]) {
    for part in hist.chunks_mut(BINS) {
        let s: f32 = part.iter().sum();
        if s > 0.0 {
            part.iter_mut().for_each(|v| *v *= 100.0 / s);
        }
    }
}

fn normal(cloud: &PointCloud, i: usize) -> Vector3<f32> {
    cloud
        .normals()
        .map_or(Vector3::z(), |n| Vector3::from(n.get(i)))
}

/// SPFH of point `i` over its neighbours `near` (normalised), `None` with no neighbour.
fn spfh(cloud: &PointCloud, i: usize, near: &[(usize, f32)]) -> Option<[f32; DIM]> {
    let mut hist = [0.0; DIM];
    let (p, n) = (cloud.vector(i), normal(cloud, i));
    let mut count = 0;
    for &(j, _) in near {
        if j == i {
            continue;
        }
        if let Some(f) = pair_features(p, n, cloud.vector(j), normal(cloud, j)) {
            add_pair(&mut hist, f, 1.0);
            count += 1;
        }
    }
    (count > 0).then(|| {
        normalise(&mut hist);
        hist
    })
}

/// FPFH of the points `features` of `cloud` (with normals) over `radius_m`; `tree` is over the
/// cloud's points.
pub fn describe(
    cloud: &PointCloud,
    tree: &Tree3,
    radius_m: f32,
    features: &[usize],
) -> Descriptors {
    let n = cloud.len();
    let near: Vec<Vec<(usize, f32)>> = features
        .par_iter()
        .map(|&i| tree.within(&cloud.point(i), radius_m))
        .collect();
    // SPFH only where an FPFH needs it: the features and their neighbours.
    let mut needed = vec![false; n];
    for list in &near {
        for &(j, _) in list {
            needed[j] = true;
        }
    }
    let spfhs: Vec<Option<[f32; DIM]>> = (0..n)
        .into_par_iter()
        .map(|j| {
            if needed[j] {
                spfh(cloud, j, &tree.within(&cloud.point(j), radius_m))
            } else {
                None
            }
        })
        .collect();
    let rows = features
        .par_iter()
        .zip(&near)
        .map(|(&i, list)| {
            let own = spfhs[i]?;
            let mut acc = [0.0f32; DIM];
            for &(j, d2) in list {
                if j == i || d2 <= 0.0 {
                    continue;
                }
                if let Some(h) = &spfhs[j] {
                    // PCL weighs by the inverse squared distance.
                    let w = 1.0 / d2;
                    acc.iter_mut().zip(h).for_each(|(a, v)| *a += w * v);
                }
            }
            normalise(&mut acc);
            Some(acc.iter().zip(&own).map(|(a, b)| a + b).collect())
        })
        .collect();
    Descriptors::from_rows(DIM, rows)
}

/// FPFH of a whole segment (the "FPFH seg" realization): the pair-feature histogram of up to
/// `pairs` random point pairs of the segment, seeded, so that it describes the segment's shape
/// rather than one neighbourhood.
pub fn describe_segment(
    cloud: &PointCloud,
    points: &[usize],
    pairs: usize,
    seed: u64,
) -> Option<Vec<f32>> {
    if points.len() < 3 {
        return None;
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut hist = [0.0; DIM];
    for _ in 0..pairs {
        let a = points[rng.random_range(0..points.len())];
        let b = points[rng.random_range(0..points.len())];
        if let Some(f) = pair_features(
            cloud.vector(a),
            normal(cloud, a),
            cloud.vector(b),
            normal(cloud, b),
        ) {
            add_pair(&mut hist, f, 1.0);
        }
    }
    normalise(&mut hist);
    Some(hist.to_vec())
}
