//! ISS key-points (intrinsic shape signatures, Zhong 2009; annex F §IV-A, ref. [20]): points
//! whose neighbourhood spreads in all three directions, by the eigenvalue ratios of its
//! density-weighted scatter matrix, kept where that spread is a local maximum.

use rayon::prelude::*;

use crate::cloud::PointCloud;
use crate::normals::scatter;
use crate::search::Tree3;

/// ISS parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IssOptions {
    /// Radius of the scatter matrix's neighbourhood, m.
    pub salient_radius_m: f32,
    /// Radius of the non-maximum suppression, m.
    pub non_max_radius_m: f32,
    /// Upper bound of λ2/λ1 (Zhong's γ21; 0.975 as in PCL's default): rejects points whose
    /// first two directions cannot be told apart, so the frame would be ambiguous.
    pub gamma21: f64,
    /// Upper bound of λ3/λ2 (γ32, 0.975 as in PCL).
    pub gamma32: f64,
    /// Fewest neighbours for a point to be considered (ours: 5, below it the scatter is noise).
    pub min_neighbours: usize,
    /// Smallest λ3/(λ1+λ2+λ3), the surface variation (ours: 0.01): below it the point lies on a
    /// plane and its λ3 is sensor noise, a maximum of which is no place to match.
    pub min_variation: f64,
}

impl Default for IssOptions {
    fn default() -> Self {
        Self {
            salient_radius_m: 1.0,
            non_max_radius_m: 0.8,
            gamma21: 0.975,
            gamma32: 0.975,
            min_neighbours: 5,
            min_variation: 0.01,
        }
    }
}

/// Indices of the ISS key-points of `cloud` (`tree` is over its points), in increasing order.
pub fn iss(cloud: &PointCloud, tree: &Tree3, opt: &IssOptions) -> Vec<usize> {
    let n = cloud.len();
    let near: Vec<Vec<(usize, f32)>> = (0..n)
        .into_par_iter()
        .map(|i| tree.within(&cloud.point(i), opt.salient_radius_m))
        .collect();
    // Zhong's weights: the inverse of each neighbour's own density, so that a densely sampled
    // patch (the LiDAR close to the robot) does not dominate the scatter.
    let saliency: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|i| {
            if near[i].len() < opt.min_neighbours {
                return 0.0;
            }
            let weights = near[i]
                .iter()
                .map(|&(j, _)| (j, 1.0 / near[j].len().max(1) as f64));
            let Some((l, _)) = scatter(cloud, weights, cloud.vector(i).cast()) else {
                return 0.0;
            };
            if l[0] <= 0.0 || l[1] <= 0.0 {
                return 0.0;
            }
            let variation = l[2] / (l[0] + l[1] + l[2]);
            if l[1] / l[0] < opt.gamma21
                && l[2] / l[1] < opt.gamma32
                && variation >= opt.min_variation
            {
                l[2]
            } else {
                0.0
            }
        })
        .collect();
    (0..n)
        .into_par_iter()
        .filter(|&i| {
            saliency[i] > 0.0
                && tree
                    .within(&cloud.point(i), opt.non_max_radius_m)
                    .iter()
                    // Ties go to the lower index, so exactly one of equal neighbours is kept.
                    .all(|&(j, _)| {
                        j == i || saliency[j] < saliency[i] || (saliency[j] == saliency[i] && j > i)
                    })
        })
        .collect()
}
