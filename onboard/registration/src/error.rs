//! The registration's errors: bad input files and clouds the pipeline cannot work on.

use std::path::PathBuf;

/// Why a cloud could not be read, written or registered.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The PLY file could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS or the PLY codec said.
        source: std::io::Error,
    },
    /// The PLY file reads but does not hold a usable point cloud.
    #[error("{path}: {reason}")]
    BadPly {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A cloud has too few points (after down-sampling or ground removal) for a stage.
    #[error("{cloud} cloud: {stage} needs at least {needed} points, has {found}")]
    TooFewPoints {
        /// `source` or `target`.
        cloud: &'static str,
        /// The stage that needed them.
        stage: &'static str,
        /// How many it needs.
        needed: usize,
        /// How many there are.
        found: usize,
    },
    /// Descriptor matching produced too few correspondences to estimate a transform.
    #[error("{found} correspondences after {stage}; a transform needs at least 3")]
    TooFewCorrespondences {
        /// The stage after which they were counted.
        stage: &'static str,
        /// How many there were.
        found: usize,
    },
    /// An option that cannot be honoured.
    #[error("invalid option: {0}")]
    InvalidOption(String),
    /// A coordinate or transform that is not finite.
    #[error("{0} is not finite")]
    NotFinite(String),
}
