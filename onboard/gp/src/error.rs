//! Errors of GP construction and fitting.

/// Why a GP could not be built or fitted.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum Error {
    /// No training point.
    #[error("no training point")]
    Empty,
    /// Points and values of different lengths.
    #[error("{points} training points but {values} values")]
    LengthMismatch {
        /// Number of points.
        points: usize,
        /// Number of values.
        values: usize,
    },
    /// A coordinate or value is NaN or infinite.
    #[error("training point or value {index} is not finite")]
    NotFinite {
        /// Index of the first offending point or value.
        index: usize,
    },
    /// A kernel hyperparameter is not positive and finite.
    #[error("kernel hyperparameter {name} = {value} is not positive and finite")]
    BadKernel {
        /// Which hyperparameter.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The covariance matrix is not positive definite even with added jitter.
    #[error("the covariance matrix of {n} points is not positive definite")]
    NotPositiveDefinite {
        /// Matrix size.
        n: usize,
    },
    /// Too few points to fit hyperparameters.
    #[error("{got} points are too few to fit a kernel (need at least {need})")]
    TooFewPoints {
        /// Points given.
        got: usize,
        /// Points needed.
        need: usize,
    },
    /// A local GP needs at least one neighbour per query.
    #[error("a local GP needs k >= 1 neighbours")]
    ZeroNeighbours,
}
