//! What can go wrong: bad grids, pushes and observations are reported, never panicked on.

use thiserror::Error;

/// Errors of the deformability estimation.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DeformError {
    /// The height grid has no node, or its size does not match `nx · ny`.
    #[error("height grid is empty or inconsistent: {0}")]
    EmptyGrid(String),
    /// A grid is too small for the cluster size (it needs an interior node and one cluster).
    #[error("grid of {nx}×{ny} nodes is too small for clusters of {cluster}×{cluster}")]
    GridTooSmall {
        /// Nodes along x.
        nx: usize,
        /// Nodes along y.
        ny: usize,
        /// Cluster side, nodes.
        cluster: usize,
    },
    /// A height, the origin or the spacing is NaN or infinite, or the spacing is not positive.
    #[error("non-finite or invalid value: {0}")]
    NonFinite(String),
    /// The push point lies outside the grid or on its fixed edge.
    #[error("push at ({x:.4}, {y:.4}) m is outside the grid's interior")]
    PushOutside {
        /// Push x, m.
        x: f64,
        /// Push y, m.
        y: f64,
    },
    /// Too few observed points for eq. 13.
    #[error("{got} observed points, need at least {need}")]
    TooFewPoints {
        /// Points given.
        got: usize,
        /// Points needed.
        need: usize,
    },
    /// A configuration value is out of its range.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// The linear system of the solver has a (numerically) zero pivot.
    #[error("singular shape-matching system at row {0}")]
    Singular(usize),
}

/// Result with [`DeformError`].
pub type Result<T> = std::result::Result<T, DeformError>;
