//! Euclidean segmentation (annex F §IV-A, as in SegMatch [15]): clusters of points each within
//! a tolerance of another point of the cluster, grown from seeds by neighbour search.

use crate::cloud::PointCloud;
use crate::search::Tree3;

/// Euclidean clustering parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SegmentationOptions {
    /// Largest gap between two points of one segment, m.
    pub tolerance_m: f32,
    /// Smallest segment kept, points.
    pub min_points: usize,
    /// Largest segment kept, points (a segment over it is the ground or a building, not an
    /// object to match).
    pub max_points: usize,
}

impl Default for SegmentationOptions {
    fn default() -> Self {
        Self {
            tolerance_m: 0.4,
            min_points: 30,
            max_points: 20_000,
        }
    }
}

/// The segments of `cloud` (`tree` over its points): each a list of point indices in
/// increasing order, segments ordered by their first point.
pub fn euclidean(cloud: &PointCloud, tree: &Tree3, opt: &SegmentationOptions) -> Vec<Vec<usize>> {
    let mut seen = vec![false; cloud.len()];
    let mut segments = Vec::new();
    for seed in 0..cloud.len() {
        if seen[seed] {
            continue;
        }
        seen[seed] = true;
        let mut members = vec![seed];
        let mut k = 0;
        while k < members.len() {
            for (j, _) in tree.within(&cloud.point(members[k]), opt.tolerance_m) {
                if !seen[j] {
                    seen[j] = true;
                    members.push(j);
                }
            }
            k += 1;
        }
        if (opt.min_points..=opt.max_points).contains(&members.len()) {
            members.sort_unstable();
            segments.push(members);
        }
    }
    segments
}
