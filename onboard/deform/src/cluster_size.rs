//! E at the best β as a function of the cluster size (annex E fig. 8b: 3×3 gave the least
//! error on the reference's foams).

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::estimate::{BetaConfig, Push, estimate_beta};
use crate::grid::HeightGrid;

/// One cluster size's estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClusterSizeError {
    /// Cluster side c (clusters of c×c nodes).
    pub cluster: usize,
    /// Best β for this size.
    pub beta: f64,
    /// E at that β, m (eq. 13).
    pub error_m: f64,
}

/// [`estimate_beta`] for each cluster side in `sizes` (the rest of `cfg` unchanged).
pub fn cluster_size_study(
    initial: &HeightGrid,
    push: Push,
    observed: &[[f64; 3]],
    sizes: &[usize],
    cfg: &BetaConfig,
) -> Result<Vec<ClusterSizeError>> {
    sizes
        .iter()
        .map(|&cluster| {
            let mut c = *cfg;
            c.sim.cluster = cluster;
            let e = estimate_beta(initial, push, observed, &c)?;
            Ok(ClusterSizeError {
                cluster,
                beta: e.beta,
                error_m: e.error_m,
            })
        })
        .collect()
}
