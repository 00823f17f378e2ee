//! Aerial picking's eyes: object detection in the down camera (reference §IV-C), the object's
//! position relative to the MAV (§IV-A, eqs. 1-3) and a tracker of its motion over time.
//!
//! Algorithms only, no I/O: frames come in as `hal::camera` buffers, positions go out as arrays.
//! Everything is allocated in the constructors; `detect`, `relative_position` and the tracker's
//! steps never touch the heap, so they run inside the control loop.

pub mod detect;
mod error;
pub mod localise;
pub mod track;

pub use detect::{Detection, Detector, DetectorConfig, HsvRange};
pub use error::VisionError;
pub use localise::relative_position;
pub use track::{ObjectTracker, TrackerConfig};
