//! The down camera: a V4L2 device ([`v4l2`]) read by a capture thread ([`capture`]), so the
//! control cycle copies the newest frame and never waits for the sensor.
//!
//! The frames reach the detector as packed RGB8 ([`convert`]); the robot file's
//! `devices.camera` names the device node, `camera.intrinsics` its size.

pub mod capture;
pub mod convert;
pub mod v4l2;

pub use capture::{
    CaptureStats, FrameSource, MAX_CONSECUTIVE_ERRORS, POLL_TIMEOUT, SourceError, ThreadedCamera,
};
pub use v4l2::{OpenError, V4l2Config, V4l2Source};

/// The real down camera: V4L2 through the capture thread.
pub type V4l2Camera = ThreadedCamera<V4l2Source>;
