//! Descriptor matching (annex F §IV-C): nearest neighbours in descriptor space, with the mutual
//! and ratio filters.
//!
//! Two searches. A k-d tree (kiddo) for FPFH's 33 dimensions; for SHOT's 352 and ESF's 640 a
//! k-d tree visits nearly every leaf, so brute force is faster there: the distances of a block
//! of source rows to every target row as one matrix product (|s|² + |t|² − 2 s·t, nalgebra's
//! blocked GEMM), blocks on all cores. `benches/registration.rs` measures both.

use std::num::NonZero;

use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use nalgebra::DMatrix;
use rayon::prelude::*;

use crate::descriptors::Descriptors;

/// How nearest neighbours are searched.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Search {
    /// k-d tree up to 64 dimensions, brute force above.
    Auto,
    /// kiddo's k-d tree (FPFH's 33 dimensions only; other widths fall back to brute force).
    KdTree,
    /// Every pair, as blocked matrix products.
    BruteForce,
}

/// Matching parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MatchOptions {
    /// Candidates per source feature (1 for key-points; segments, fewer and less distinctive,
    /// take several and leave the choice to the geometric check).
    pub k: usize,
    /// Keep a pair only if each is the other's nearest neighbour (k = 1 only).
    pub mutual: bool,
    /// Lowe's ratio test: keep a pair only if its distance is under this fraction of the
    /// second-nearest's (k = 1 only).
    pub ratio: Option<f32>,
    /// The search.
    pub search: Search,
}

impl Default for MatchOptions {
    fn default() -> Self {
        Self {
            k: 1,
            mutual: false,
            ratio: None,
            search: Search::Auto,
        }
    }
}

/// A source feature and a target feature declared to be the same place.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    /// Row of the source descriptors.
    pub source: usize,
    /// Row of the target descriptors.
    pub target: usize,
    /// Squared descriptor distance.
    pub distance2: f32,
}

/// For every row of `queries`, the `k` nearest valid rows of `base` as (row, squared
/// distance), nearest first (empty for an invalid query row).
pub fn nearest_k(
    queries: &Descriptors,
    base: &Descriptors,
    k: usize,
    search: Search,
) -> Vec<Vec<(usize, f32)>> {
    let use_tree = matches!(search, Search::Auto | Search::KdTree)
        && queries.dim() == crate::descriptors::fpfh::DIM;
    if use_tree && base.dim() == crate::descriptors::fpfh::DIM {
        kd_nearest::<{ crate::descriptors::fpfh::DIM }>(queries, base, k)
    } else {
        brute_nearest(queries, base, k)
    }
}

fn kd_nearest<const K: usize>(
    queries: &Descriptors,
    base: &Descriptors,
    k: usize,
) -> Vec<Vec<(usize, f32)>> {
    let rows: Vec<usize> = (0..base.len()).filter(|&i| base.is_valid(i)).collect();
    let points: Vec<[f32; K]> = rows
        .iter()
        .map(|&i| {
            let mut p = [0.0; K];
            p.copy_from_slice(base.row(i));
            p
        })
        .collect();
    let (Some(k), false) = (NonZero::new(k), points.is_empty()) else {
        return vec![Vec::new(); queries.len()];
    };
    let tree: ImmutableKdTree<f32, u32, K, 32> = ImmutableKdTree::new_from_slice(&points);
    (0..queries.len())
        .into_par_iter()
        .map(|q| {
            if !queries.is_valid(q) {
                return Vec::new();
            }
            let mut p = [0.0; K];
            p.copy_from_slice(queries.row(q));
            tree.nearest_n::<SquaredEuclidean>(&p, k)
                .into_iter()
                .map(|n| (rows[n.item as usize], n.distance))
                .collect()
        })
        .collect()
}

/// Source rows per matrix product: a block's distances to 10 000 targets stay in cache-sized
/// pieces (ours).
const BLOCK: usize = 256;

fn brute_nearest(queries: &Descriptors, base: &Descriptors, k: usize) -> Vec<Vec<(usize, f32)>> {
    let dim = base.dim();
    let rows: Vec<usize> = (0..base.len()).filter(|&i| base.is_valid(i)).collect();
    if rows.is_empty() || k == 0 || queries.dim() != dim {
        return vec![Vec::new(); queries.len()];
    }
    let mut flat = Vec::with_capacity(rows.len() * dim);
    for &i in &rows {
        flat.extend_from_slice(base.row(i));
    }
    // Column j is base row rows[j].
    let targets = DMatrix::from_column_slice(dim, rows.len(), &flat);
    let target_norms: Vec<f32> = (0..rows.len())
        .map(|j| targets.column(j).norm_squared())
        .collect();
    let starts: Vec<usize> = (0..queries.len()).step_by(BLOCK).collect();
    starts
        .par_iter()
        .flat_map_iter(|&start| {
            let end = (start + BLOCK).min(queries.len());
            let block = DMatrix::from_column_slice(
                dim,
                end - start,
                &queries.data()[start * dim..end * dim],
            );
            // dots[(j, q)] = target j · query q: each query's column is contiguous.
            let dots = targets.tr_mul(&block);
            (start..end)
                .map(|q| {
                    if !queries.is_valid(q) {
                        return Vec::new();
                    }
                    let qn = block.column(q - start).norm_squared();
                    let column = dots.column(q - start);
                    let mut best: Vec<(usize, f32)> = Vec::with_capacity(k + 1);
                    for (j, dot) in column.iter().enumerate() {
                        let d2 = (qn + target_norms[j] - 2.0 * dot).max(0.0);
                        if best.len() < k || d2 < best[best.len() - 1].1 {
                            let at = best.partition_point(|b| b.1 <= d2);
                            best.insert(at, (rows[j], d2));
                            best.truncate(k);
                        }
                    }
                    best
                })
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Matches source features to target features by descriptor.
pub fn match_descriptors(
    source: &Descriptors,
    target: &Descriptors,
    opt: &MatchOptions,
) -> Vec<Match> {
    let k = opt.k.max(1);
    let want = if k == 1 && opt.ratio.is_some() { 2 } else { k };
    let forward = nearest_k(source, target, want, opt.search);
    if k > 1 {
        return forward
            .iter()
            .enumerate()
            .flat_map(|(s, list)| {
                list.iter().map(move |&(t, d2)| Match {
                    source: s,
                    target: t,
                    distance2: d2,
                })
            })
            .collect();
    }
    let backward = if opt.mutual {
        nearest_k(target, source, 1, opt.search)
    } else {
        Vec::new()
    };
    forward
        .iter()
        .enumerate()
        .filter_map(|(s, list)| {
            let &(t, d2) = list.first()?;
            if opt.mutual && backward[t].first().map(|b| b.0) != Some(s) {
                return None;
            }
            if let (Some(r), Some(&(_, second))) = (opt.ratio, list.get(1)) {
                // Squared distances: the ratio squared.
                if d2 > r * r * second {
                    return None;
                }
            }
            Some(Match {
                source: s,
                target: t,
                distance2: d2,
            })
        })
        .collect()
}
