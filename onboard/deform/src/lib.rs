//! Deformability of terrain from one push (annex E, "Active Perception and Modeling of
//! Deformable Surfaces using Gaussian Processes and Position-based Dynamics", §III-B and §III-C).
//!
//! The arm pushes the terrain at one point; the depth camera gives the surface before (a height
//! grid, the GP mean: [`HeightGrid`]) and after (the observed deformed points X̄). A virtual
//! object — the initial surface, fixed at its border, with the node nearest the push held at the
//! pushed depth — is simulated by meshless shape matching ([`shape_matching`]: linear or
//! quadratic fits on overlapping 3×3 clusters, eqs. 6-12) for β values sampled uniformly in
//! [0, 1); the β whose equilibrium g^β lies closest to X̄ (eq. 13) is the deformability
//! ([`estimate_beta`]). [`cluster_size`] repeats the estimate for several cluster sizes
//! (fig. 8b).
//!
//! f64, SI units, x and y horizontal, z up.

pub(crate) mod banded;
pub mod cluster;
pub mod cluster_size;
pub mod error;
pub mod estimate;
pub mod grid;
pub mod polar;
pub mod shape_matching;

pub use cluster::{ClusterModel, Fit, Mode};
pub use cluster_size::{ClusterSizeError, cluster_size_study};
pub use error::{DeformError, Result};
pub use estimate::{BetaConfig, BetaEstimate, Push, error_eq13, estimate_beta, pushed_pin};
pub use grid::HeightGrid;
pub use polar::polar_rotation;
pub use shape_matching::{Pin, ShapeMatching, SimConfig, Simulation};
