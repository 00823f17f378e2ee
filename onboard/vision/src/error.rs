//! Why a detector could not be built or a frame not be read.

use hal::camera::PixelFormat;

/// Errors of the vision crate; each names the key or the frame field at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VisionError {
    /// A configuration value is out of its range.
    #[error("vision config `{key}`: {reason}")]
    InvalidConfig {
        /// The configuration key.
        key: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The frame's size differs from the calibrated camera's.
    #[error("frame is {got_width}x{got_height}, the camera is calibrated for {width}x{height}")]
    FrameSize {
        /// Calibrated width, pixels.
        width: u32,
        /// Calibrated height, pixels.
        height: u32,
        /// The frame's width.
        got_width: u32,
        /// The frame's height.
        got_height: u32,
    },
    /// The frame is not RGB8.
    #[error("frame format {0:?}, the detector reads Rgb8")]
    FrameFormat(PixelFormat),
    /// The frame's buffer or stride is too short for its stated size.
    #[error(
        "frame buffer of {got} bytes (stride {stride}) is shorter than the {needed} its size needs"
    )]
    FrameBuffer {
        /// Bytes needed.
        needed: usize,
        /// Bytes given.
        got: usize,
        /// The frame's stated stride.
        stride: u32,
    },
}
