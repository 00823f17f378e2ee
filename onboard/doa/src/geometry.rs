//! Where the adapters sit on the robot and which antenna each has (annex C fig. 3): the hardware
//! description lives in `hal::antenna`; re-exported here for the estimator's users.

pub use hal::antenna::{
    AdapterGeometry, DEFAULT_CENTRE_ANTENNA, DEFAULT_CORNER_ANTENNA, corner_index,
    ugv_default_adapters,
};
