//! Errors of the tactile explorer.

use std::path::PathBuf;

/// Why a stage could not run.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The GP could not be built or fitted.
    #[error("Gaussian process: {0}")]
    Gp(#[from] gp::Error),
    /// Too few points for the stage.
    #[error("{what}: {got} points, need at least {need}")]
    TooFewPoints {
        /// Which input.
        what: &'static str,
        /// Points given.
        got: usize,
        /// Points needed.
        need: usize,
    },
    /// A point, tip position or force is NaN or infinite.
    #[error("{what} {index} is not finite")]
    NotFinite {
        /// Which input.
        what: &'static str,
        /// Index of the first offending element.
        index: usize,
    },
    /// A configuration value is out of range.
    #[error("parameter {name} = {value} is out of range")]
    BadParameter {
        /// Which parameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The points' xy are all on one line (or one point): no triangle.
    #[error("the points' xy span no triangle (all collinear or coincident)")]
    NoTriangles,
    /// The triangulation rejected a point.
    #[error("triangulation: {0}")]
    Triangulation(String),
    /// The sampling grid would be too large.
    #[error("a grid of {cells} cells is over the limit of {limit}")]
    GridTooLarge {
        /// Cells asked for.
        cells: usize,
        /// Most cells allowed.
        limit: usize,
    },
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}
