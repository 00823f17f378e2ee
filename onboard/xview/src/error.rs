//! Why X-View could not be configured, read a frame or localize.

/// Errors of X-View; each names the key, the frame field or the stage at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum XViewError {
    /// A configuration value is out of its range.
    #[error("xview config `{key}`: {reason}")]
    InvalidConfig {
        /// The configuration key.
        key: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The frame's channels do not have width × height entries.
    #[error("frame is {width}x{height} but has {class_len} class and {depth_len} depth entries")]
    FrameSize {
        /// Stated width, pixels.
        width: u32,
        /// Stated height, pixels.
        height: u32,
        /// Entries of the class channel.
        class_len: usize,
        /// Entries of the depth channel.
        depth_len: usize,
    },
    /// The query graph has no vertex: no frame added, or no blob in any of them.
    #[error("the query graph is empty")]
    EmptyQuery,
    /// No query vertex shares a random walk with any database vertex.
    #[error("no descriptor match between the query and the database")]
    NoMatches,
    /// RANSAC found no transformation supported by enough matches.
    #[error("no consensus: at most {inliers} consistent matches, {needed} needed")]
    NoConsensus {
        /// The best hypothesis' support.
        inliers: usize,
        /// The configured minimum.
        needed: usize,
    },
    /// The Gauss-Newton normal equations could not be solved.
    #[error("back-end: {0}")]
    BackEnd(&'static str),
}
