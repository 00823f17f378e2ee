//! The tactile mission kinds (§1.3.2): `explore` (annex D: active tactile exploration of a
//! table) and `deform` (annex E: the deformability map of foams). Both touch through the CAN
//! path: the arm graph of the robot file in the one control loop, the real drivers on the
//! simulated bus, one lock-step run per touch ([`probe`]).

pub mod cloud;
pub mod deform;
pub mod explore;
pub mod link;
pub mod pictures;
pub mod probe;
pub mod report;
