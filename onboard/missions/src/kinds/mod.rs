//! The mission kinds: each builds its world and graph, runs them on a driver, and scores the
//! run from ground truth the controller never sees.

pub mod arm_touch;
pub mod doa_eval;
pub mod doa_matrix;
pub mod formation_carry;
pub mod formation_distributed;
pub mod mav_pick;
pub mod navigation;
pub mod rcamp;
pub mod registration;
pub mod tactile;
pub mod teleop;
pub mod ugv;
pub mod xview;
