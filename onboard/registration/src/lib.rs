//! 3-D registration of a UGV's LiDAR map into a UAV's reconstructed map (annex F, "3D
//! Registration of Aerial and Ground Robots for Disaster Response").
//!
//! The pipeline of annex F §IV: feature extraction (ISS key-points or Euclidean segments),
//! description (FPFH, SHOT or ESF), matching (nearest neighbour in descriptor space) and
//! transformation estimation (RANSAC-based or FGR), then an ICP refinement (fig. 2). The eleven
//! realizations of table I and §IV-E are [`Method`]; [`register`] runs one of them.
//!
//! A planner, not a real-time task (DESIGN.md): it allocates freely and uses every core through
//! `rayon` for the per-point work.
//!
//! Scale: annex F scales the UAV map before registration (by GPS outdoors, by the building's
//! windows indoors, §V-A), so [`register`] estimates a rigid SE(3) transform; a known scale error
//! is taken out first with [`PointCloud::scaled`] or [`PointCloud::transformed`].

pub mod cloud;
pub mod command;
pub mod descriptors;
pub mod error;
pub mod estimation;
pub mod footprint;
pub mod ground;
pub mod icp;
pub mod keypoints;
pub mod matching;
pub mod method;
pub mod normals;
pub mod pipeline;
pub mod ply;
pub mod search;
pub mod segmentation;

pub use cloud::{Normals, PointCloud};
pub use error::Error;
pub use method::Method;
pub use pipeline::{
    MatchCheck, PreparedMap, RegistrationOptions, RegistrationResult, StageTimes, check_matches,
    prepare_map, register, register_to_map,
};
