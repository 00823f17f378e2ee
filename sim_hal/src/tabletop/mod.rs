//! A simulated table top for touch exploration and deformability (annex D §V-A/§V-B: holes,
//! reflective patches and occluding boxes explored by touch; annex E §III-D/§IV: foams pushed
//! by the arm and the dent seen by a depth camera), in the arm's base frame:
//!
//! - [`scene`]: the table, its holes, patches, solids and foams; ray casting, heights and the
//!   spherical tool tip's contact ([`SceneContact`] is the arm world's [`crate::arm::ContactModel`]);
//! - [`foam`]: the foams' Winkler–Pasternak mechanics and dents (not shape matching);
//! - [`camera`]: the PrimeSense-like depth camera, its noise, the arm as an occluder, PLY out;
//! - [`scenarios`]: the seeded scenes of annex D tables I–II and annex E table I with their
//!   truth.
//!
//! Ground truth is for scoring only; onboard code sees the camera's clouds and the arm's
//! sensors.

pub mod camera;
pub mod foam;
pub mod scenarios;
pub mod scene;
mod vec;

pub use crate::arm::Contact;
pub use camera::{
    ArmOccluder, CameraConfig, CameraPose, CropBox, DepthCamera, DepthNoise, write_ply,
};
pub use foam::FoamMechanics;
pub use scenarios::{
    DeformScenario, ExploreScenario, FoamRegion, NoSuchCase, Region, TerrainLabel, deform_table1,
    deform_table1_at, explore_table1, explore_table1_at, explore_table2, explore_table2_at,
};

pub use scene::{
    Footprint, Hardness, Hit, HitKind, OPTOFORCE_TIP_RADIUS_M, OpenSide, RIGID_STIFFNESS_NPM,
    Scene, SceneContact,
};
