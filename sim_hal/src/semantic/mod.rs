//! A seeded semantic world for X-View (reference annex G): a procedurally generated urban district
//! of boxes and cylinders, trajectories along its streets, and a ray-casting renderer of segmented
//! frames with depth from a ground camera and an aerial one.
//!
//! The renderer knows instances (each pixel carries its object's instance id) so that tests can
//! score; X-View itself is only handed the class and the depth. Poses are `nalgebra::Isometry3`
//! in the world frame (ENU, z up); cameras use the optical convention (x right, y down, z along
//! the view), mounted on a body whose x is forward and z up (REP-103).

mod class;
mod layout;
mod noise;
mod render;
mod solid;
mod trajectory;
mod world;

pub use class::SemanticClass;
pub use noise::SegmentationNoise;
pub use render::{CameraModel, Mount, SegmentedFrame};
pub use solid::Solid;
pub use trajectory::{OdometryConfig, aerial_over, aerial_survey, ground_trajectory, odometry};
pub use world::{Instance, SemanticWorld, WorldConfig};
