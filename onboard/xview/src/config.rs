//! X-View's parameters, with the reference's values where it gives them (annex G §IV-D).

use crate::XViewError;

/// Blob extraction (annex G §III-B).
#[derive(Debug, Clone, PartialEq)]
pub struct BlobConfig {
    /// Class ids that become vertices; the others are rejected (annex G §IV-B keeps 6 of 13
    /// classes on Airsim).
    pub classes: Vec<u8>,
    /// Radius of the dilation and the erosion that smooth each class mask, pixels. The reference
    /// uses 4 on its full-size images; ours are a quarter as wide, so 1 is the same magnitude.
    pub morphology_radius_px: u8,
    /// Blobs with fewer pixels (after smoothing) are dropped. Our choice for 160×120 frames.
    pub min_blob_pixels: usize,
    /// Pixels farther than this along their ray are not back-projected; a blob with no pixel
    /// left has no centre and is dropped. Our choice: far pixels are few and noisy.
    pub max_range_m: f64,
}

/// Graph assembly (annex G §III-B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraphConfig {
    /// Same-class vertices closer than this merge into the first observation (annex G: 15 m on
    /// Airsim, 10 m on SYNTHIA).
    pub merge_distance_m: f64,
    /// Vertices closer than this (3-D) are joined by an edge. Our choice.
    pub edge_distance_m: f64,
}

/// Random-walk descriptors (annex G §III-C).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkConfig {
    /// Walks per vertex, n (annex G Fig. 6a: 200).
    pub walks: usize,
    /// Steps per walk, m (annex G Fig. 6a: 3-5 for graphs of 20-40 vertices); at most 7, the
    /// walk and its seed label packed in a u64.
    pub depth: usize,
    /// Seed of the walks; the query and the database use the same.
    pub seed: u64,
}

/// Descriptor matching (annex G §III-D).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatchConfig {
    /// Database matches kept per query vertex, the k best by similarity. Our choice.
    pub top_k: usize,
    /// Matches with a lower similarity (0-1) are dropped. Our choice.
    pub min_similarity: f64,
}

/// Localization back-end (annex G §III-E).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BackEndConfig {
    /// RANSAC hypotheses drawn (pairs of matches).
    pub ransac_iterations: usize,
    /// A match is consistent with a hypothesis if its query vertex lands this close to its
    /// database vertex. Our choice: the merging distance, half the worst offset of one vertex
    /// between two graphs (annex G §IV-C).
    pub inlier_distance_m: f64,
    /// Fewer consistent matches than this: no localization.
    pub min_inliers: usize,
    /// Gauss-Newton iterations at most.
    pub gauss_newton_iterations: usize,
    /// Odometry standard deviation per step: translation, metres.
    pub odometry_sigma_m: f64,
    /// Odometry standard deviation per step: yaw, radians.
    pub odometry_sigma_rad: f64,
    /// Robot-to-vertex observation standard deviation for a vertex's first observation, metres.
    pub observation_sigma_m: f64,
    /// The same for later observations merged into it (they saw a blob up to the merging
    /// distance away), metres.
    pub reobservation_sigma_m: f64,
    /// Matching constraint standard deviation, metres.
    pub match_sigma_m: f64,
    /// Seed of RANSAC's samples.
    pub seed: u64,
}

/// All of X-View's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct XViewConfig {
    /// Blob extraction.
    pub blobs: BlobConfig,
    /// Graph assembly.
    pub graph: GraphConfig,
    /// Descriptors.
    pub walks: WalkConfig,
    /// Matching.
    pub matching: MatchConfig,
    /// Back-end.
    pub back_end: BackEndConfig,
}

impl XViewConfig {
    /// The reference's Airsim operating point where it gives one (merging 15 m, n = 200, m = 3),
    /// ours elsewhere, for the given classes.
    pub fn airsim(classes: Vec<u8>) -> Self {
        Self {
            blobs: BlobConfig {
                classes,
                morphology_radius_px: 1,
                min_blob_pixels: 20,
                max_range_m: 50.0,
            },
            graph: GraphConfig {
                merge_distance_m: 15.0,
                edge_distance_m: 20.0,
            },
            walks: WalkConfig {
                walks: 200,
                depth: 3,
                seed: 1,
            },
            matching: MatchConfig {
                top_k: 3,
                min_similarity: 0.1,
            },
            back_end: BackEndConfig {
                ransac_iterations: 2000,
                inlier_distance_m: 15.0,
                min_inliers: 4,
                gauss_newton_iterations: 10,
                odometry_sigma_m: 0.05,
                odometry_sigma_rad: 0.005,
                observation_sigma_m: 1.0,
                reobservation_sigma_m: 7.5,
                match_sigma_m: 7.5,
                seed: 2,
            },
        }
    }

    /// Checks every value's range.
    pub fn validate(&self) -> Result<(), XViewError> {
        let bad = |key, reason| Err(XViewError::InvalidConfig { key, reason });
        if self.blobs.classes.is_empty() {
            return bad("blobs.classes", "no class would become a vertex");
        }
        if self.blobs.classes.contains(&crate::walks::END) {
            return bad("blobs.classes", "255 is reserved for the end of a walk");
        }
        if self.blobs.min_blob_pixels == 0 {
            return bad("blobs.min_blob_pixels", "must be at least 1");
        }
        if !positive(self.blobs.max_range_m) {
            return bad("blobs.max_range_m", "must be positive");
        }
        if !positive(self.graph.merge_distance_m) {
            return bad("graph.merge_distance_m", "must be positive");
        }
        if !positive(self.graph.edge_distance_m) {
            return bad("graph.edge_distance_m", "must be positive");
        }
        if self.walks.walks == 0 {
            return bad("walks.walks", "must be at least 1");
        }
        if self.walks.depth == 0 || self.walks.depth > crate::walks::MAX_DEPTH {
            return bad("walks.depth", "must be 1 to 7");
        }
        if self.matching.top_k == 0 {
            return bad("matching.top_k", "must be at least 1");
        }
        if !(0.0..=1.0).contains(&self.matching.min_similarity) {
            return bad("matching.min_similarity", "must be within 0-1");
        }
        let b = &self.back_end;
        if b.ransac_iterations == 0 {
            return bad("back_end.ransac_iterations", "must be at least 1");
        }
        if !positive(b.inlier_distance_m) {
            return bad("back_end.inlier_distance_m", "must be positive");
        }
        if b.min_inliers < 2 {
            return bad(
                "back_end.min_inliers",
                "two matches fix x, y, z and yaw: at least 2",
            );
        }
        for (key, v) in [
            ("back_end.odometry_sigma_m", b.odometry_sigma_m),
            ("back_end.odometry_sigma_rad", b.odometry_sigma_rad),
            ("back_end.observation_sigma_m", b.observation_sigma_m),
            ("back_end.reobservation_sigma_m", b.reobservation_sigma_m),
            ("back_end.match_sigma_m", b.match_sigma_m),
        ] {
            if !positive(v) {
                return bad(key, "a standard deviation must be positive");
            }
        }
        Ok(())
    }
}

/// Finite and above zero (NaN is neither).
fn positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        let c = XViewConfig::airsim(vec![1, 4]);
        assert_eq!(c.validate(), Ok(()));
        let mut bad = c.clone();
        bad.walks.depth = 8;
        assert!(matches!(
            bad.validate(),
            Err(XViewError::InvalidConfig {
                key: "walks.depth",
                ..
            })
        ));
        let mut bad = c;
        bad.blobs.classes.clear();
        assert!(bad.validate().is_err());
    }
}
