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
//!
//! ```
//! use deform::{BetaConfig, HeightGrid, Push, ShapeMatching, estimate_beta, pushed_pin};
//!
//! // A flat 10 × 10 cm patch at 1 cm, pushed 5 mm down in its middle.
//! let before = HeightGrid::from_fn([0.0, 0.0], 0.01, 11, 11, |_, _| 0.0)?;
//! let push = Push { xy: [0.05, 0.05], depth_m: 0.005 };
//! // An observation: here the simulator's own dent for β = 0.4.
//! let cfg = BetaConfig { samples: 10, ..BetaConfig::default() };
//! let sim = ShapeMatching::new(&before, cfg.sim)?.simulate(0.4, &[pushed_pin(&before, &push)?])?;
//! let estimate = estimate_beta(&before, push, &sim.positions, &cfg)?;
//! assert!((estimate.beta - 0.4).abs() < 1e-9);
//! # Ok::<(), deform::DeformError>(())
//! ```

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
