//! Active tactile exploration of a visible and reachable surface (annex D, "Active Exploration
//! Using Gaussian Random Fields and Gaussian Process Implicit Surfaces").
//!
//! The process flow of annex D fig. 3, one module per box:
//!
//! - [`grf`]: the terrain's Gaussian random field, heights z over xy (§III-A, eqs. 1-5).
//! - [`triangulation`]: the 2.5-D Delaunay triangulation of the points' xy (§IV-A).
//! - [`roi`]: the ROI selector: the most uncertain large triangles become touch targets (§IV-A).
//! - [`tactile_points`]: one touch's samples → above / on / below training points (§IV-B, §V-A).
//! - [`gpis`]: the Gaussian process implicit surface (§III-B, eq. 6) and Algorithm 1's test set.
//! - [`isosurface`]: the GPIS's zero level set as a triangle mesh, written as PLY.
//! - [`classify`]: the threshold classifier T_h, hole / flat / object (tables I-II).
//! - [`explore`]: one exploration step for the mission, and the [`explore::Model`] that takes
//!   each touch.
//!
//! Frames: x, y horizontal, z up, metres; the same frame for points, tips and forces. A
//! planner-side library: it allocates, uses every core through `rayon`, and does no I/O but
//! [`isosurface::write_mesh_ply`].

pub mod classify;
pub mod error;
pub mod explore;
pub mod gpis;
pub mod grf;
pub mod isosurface;
pub mod roi;
pub mod tactile_points;
pub mod triangulation;

pub use classify::{Classification, ClassifierConfig, TerrainClass};
pub use error::Error;
pub use explore::{ExploreConfig, Model, Step, StepTimes};
pub use gpis::{Gpis, GpisConfig};
pub use grf::{GrfConfig, TerrainGrf};
pub use isosurface::{Mesh, Volume};
pub use roi::{RoiConfig, Target};
pub use tactile_points::{Label, TactileConfig, TactilePoint, TactileSample};
pub use triangulation::Triangle;

/// Err unless every point is finite; `what` names the set in the error.
pub(crate) fn check_finite<const D: usize>(
    what: &'static str,
    points: &[[f64; D]],
) -> Result<(), Error> {
    match points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        Some(index) => Err(Error::NotFinite { what, index }),
        None => Ok(()),
    }
}

/// Err unless `value` is positive and finite.
pub(crate) fn check_positive(name: &'static str, value: f64) -> Result<(), Error> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::BadParameter { name, value })
    }
}
